"""Shared by the viewer (`cage.view`) and recordings (`cage.record`): triangle meshes of
the scene's collision shapes, their colours, the motion to play back and the shapes'
poses along it.

Entry points: :func:`shape_meshes` (one mesh per shape, in the shape's own frame),
:func:`playback` (times, configurations and every shape's pose per frame),
:func:`feasibility_markers` (an experiment's placements as coloured floor markers).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

from . import _cage

# RGB colours, 0-255: the arm, its hand, the articulated object, the obstacles.
ARM = (150, 160, 175)
HAND = (235, 140, 40)
OBJECT = (170, 120, 80)
HANDLE = (200, 60, 60)
ENVIRONMENT = (120, 120, 120)
ITEM = (70, 140, 200)


@dataclass
class ShapeMesh:
    """One collision shape as a triangle mesh in its own frame."""

    group: str
    owner: str
    kind: str
    vertices: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3) uint32
    color: tuple[int, int, int]


def _box(h: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    x, y, z = h
    v = np.array([[sx * x, sy * y, sz * z] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    f = np.array(
        [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
         [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    )
    return v, f


def _sphere(r: float, rings: int = 8, segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    v = [[0.0, 0.0, r]]
    for i in range(1, rings):
        th = math.pi * i / rings
        for j in range(segments):
            ph = 2 * math.pi * j / segments
            v.append([r * math.sin(th) * math.cos(ph), r * math.sin(th) * math.sin(ph), r * math.cos(th)])
    v.append([0.0, 0.0, -r])
    f = []
    for j in range(segments):
        f.append([0, 1 + j, 1 + (j + 1) % segments])
    for i in range(rings - 2):
        a, b = 1 + i * segments, 1 + (i + 1) * segments
        for j in range(segments):
            k = (j + 1) % segments
            f += [[a + j, b + j, b + k], [a + j, b + k, a + k]]
    last = len(v) - 1
    a = 1 + (rings - 2) * segments
    for j in range(segments):
        f.append([a + j, last, a + (j + 1) % segments])
    return np.array(v), np.array(f)


def _cylinder(r: float, length: float, segments: int = 24, caps: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Along z, centred; `caps` > 0 adds conical ends that far out (a capsule drawn coarsely)."""
    h = 0.5 * length
    ring = [(r * math.cos(2 * math.pi * j / segments), r * math.sin(2 * math.pi * j / segments)) for j in range(segments)]
    v = [[x, y, -h] for x, y in ring] + [[x, y, h] for x, y in ring] + [[0, 0, -h - caps], [0, 0, h + caps]]
    f = []
    for j in range(segments):
        k = (j + 1) % segments
        f += [[j, k, segments + k], [j, segments + k, segments + j]]
        f += [[2 * segments, k, j], [2 * segments + 1, segments + j, segments + k]]
    return np.array(v), np.array(f)


def _mesh_of(s: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    kind = s["kind"]
    if kind == "box":
        return _box(s["half_extents"])
    if kind == "sphere":
        return _sphere(s["radius"])
    if kind == "cylinder":
        return _cylinder(s["radius"], s["length"])
    if kind == "capsule":
        v, f = _cylinder(s["radius"], s["length"], caps=s["radius"])
        return v, f
    return np.asarray(s["vertices"], dtype=float), np.asarray(s["faces"], dtype=np.int64)


def shape_meshes(scene: "_cage.Scene") -> list[ShapeMesh]:
    """Every collision shape of the scene as a mesh: those ``Scene.shapes`` lists, in its
    order, then the items' (``Scene.item_shapes``)."""
    hand = set(scene.robot.hand_links)
    out = []
    for s in [*scene.shapes(scene.home), *scene.item_shapes()]:
        v, f = _mesh_of(s)
        if s["group"] == "robot":
            color = HAND if s["owner"] in hand else ARM
        elif s["group"] == "object":
            color = OBJECT
        elif s["group"] == "item":
            color = ITEM
        else:
            color = ENVIRONMENT
        out.append(ShapeMesh(s["group"], s["owner"], s["kind"], v.astype(np.float32), f.astype(np.uint32), color))
    return out


@dataclass
class Playback:
    """Frames to play: times (n,), q (n, dof), rho (n, k), grasp (n,), the base (4x4), and
    every shape's world pose per frame (n, shapes, 4, 4)."""

    kind: str
    t: np.ndarray
    q: np.ndarray
    rho: np.ndarray
    grasp: np.ndarray
    base: np.ndarray
    poses: np.ndarray


def playback(scene: "_cage.Scene", plan: Any = None, force: bool = False) -> Playback:
    """The motion of `plan` (a Plan, the dict `cage.task` returns, a plan or trajectory file),
    or the scene standing still at home with the object at its start when `plan` is None;
    with every shape's pose per frame, in the order of :func:`shape_meshes` (the items
    carried where the motion holds them). A file made for another scene (or for this one
    before it changed) is refused unless `force`."""
    if isinstance(plan, os.PathLike):
        plan = os.fspath(plan)
    m = _cage.motion(scene, plan, force)
    q = np.ascontiguousarray(m["q"], dtype=float)
    rho = np.ascontiguousarray(m["rho"], dtype=float)
    base = np.asarray(m["base"], dtype=float)
    poses = scene.shape_poses(q, rho, base)
    items = scene.item_shapes()
    if items:
        names = scene.items
        item_poses = np.asarray(m["item_poses"], dtype=float)
        extra = np.stack(
            [np.einsum("nij,jk->nik", item_poses[:, names.index(s["owner"])], s["pose"]) for s in items], axis=1
        )
        poses = np.concatenate([poses, extra], axis=1)
    return Playback(str(m["kind"]), np.asarray(m["t"], dtype=float), q, rho, np.asarray(m["grasp"]), base, poses)


def quat_wxyz(m: np.ndarray) -> np.ndarray:
    """Rotation of a 4x4 pose as a unit quaternion (w, x, y, z)."""
    return np.asarray(_cage.matrix_to_xyz_quat_wxyz(np.ascontiguousarray(m, dtype=float))[1])


def records_of(experiment: Any) -> list[dict[str, Any]]:
    """An experiment's records: a DataFrame, a list of dicts, what `cage.experiment` returns
    ((records, summary)), an experiment folder or its records.jsonl."""
    if isinstance(experiment, tuple) and len(experiment) == 2:
        experiment = experiment[0]
    if isinstance(experiment, (str, os.PathLike)):
        path = os.fspath(experiment)
        if os.path.isdir(path):
            path = os.path.join(path, "records.jsonl")
        with open(path, encoding="utf-8") as fh:
            rows = []
            for i, line in enumerate(fh):
                line = line.strip()
                if not line:
                    continue
                try:
                    rows.append(json.loads(line))
                except json.JSONDecodeError as e:
                    raise _cage.InvalidValueError(f"{path}: line {i + 1}: not a record: {e}") from None
            return rows
    if hasattr(experiment, "to_dict"):
        return list(experiment.to_dict("records"))
    return list(experiment)


def feasibility_markers(experiment: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per placement of an experiment: floor position (P, 3), heading (P,) and colour (P, 3):
    blue where the rigid baseline solves too, green where only the relaxed planners do,
    red where none does."""
    by: dict[int, dict[str, Any]] = {}
    for r in records_of(experiment):
        for key in ("trial", "x", "y", "yaw", "planner", "status"):
            if key not in r:
                raise _cage.InvalidValueError(f"experiment records: a record without `{key}`: {r}")
        e = by.setdefault(int(r["trial"]), {"x": r["x"], "y": r["y"], "yaw": r["yaw"], "fixed": False, "relaxed": False})
        if r["status"] == "solved":
            e["fixed" if r["planner"] == "fixed" else "relaxed"] = True
    trials = sorted(by)
    pos = np.array([[by[t]["x"], by[t]["y"], 0.005] for t in trials], dtype=float).reshape(-1, 3)
    yaw = np.array([by[t]["yaw"] for t in trials], dtype=float)
    col = np.array(
        [(40, 90, 220) if by[t]["fixed"] else (40, 170, 60) if by[t]["relaxed"] else (210, 50, 50) for t in trials],
        dtype=np.uint8,
    ).reshape(-1, 3)
    return pos, yaw, col


def grasp_frames(scene: "_cage.Scene", grasps: "_cage.GraspSet", rho: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
    """World poses (N, 4, 4) of a grasp set's grasps with the object at rho (default start),
    and a mask of the contact grasps."""
    tf = scene.task_frame(rho) if rho is not None else scene.task_frame()
    poses = np.einsum("ij,njk->nik", tf, grasps.poses)
    mask = np.zeros(len(grasps), dtype=bool)
    mask[grasps.contact] = True
    return poses, mask
