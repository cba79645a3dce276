"""Plans as rerun recordings: ``cage.record(scene, plan, path="plan.rrd")``.

The recording holds every collision shape once as a mesh (static) and its pose at every
frame of the plan on the timeline ``t`` (seconds), under ``world/<group>/<link>/<k>``:
``world/robot/...``, ``world/object/...``, ``world/environment/...``. Open it with
``rerun plan.rrd``.

Entry point: :func:`record` (write a recording, return a summary).
"""
from __future__ import annotations

import os
from typing import Any, Optional, Union

import numpy as np

from . import _cage, _motion
from ._extras import need


def record(scene: "_cage.Scene", plan: Any, path: Union[str, "os.PathLike[str]"] = "plan.rrd",
           grasps: Optional["_cage.GraspSet"] = None, overwrite: bool = False,
           force: bool = False) -> dict[str, Any]:
    """Write `plan` (a Plan, the dict ``cage.task`` returns, or a plan or trajectory file)
    moving in `scene` to the rerun recording `path`; `grasps` adds the grasp set as points
    around the handle. An existing file is refused unless `overwrite`; a plan file made for
    another scene (or for this one before it changed) unless `force`. Returns
    ``{path, frames, shapes, duration}``."""
    rr = need("rerun", "view", "cage.record")
    path = os.fspath(path)
    if os.path.exists(path) and not overwrite:
        raise _cage.CageIOError(f"{path} exists; pass overwrite=True to replace it")
    pb = _motion.playback(scene, plan, force)
    meshes = _motion.shape_meshes(scene)
    rec = rr.RecordingStream("cage", recording_id=f"cage-{scene.name}")
    tmp = f"{path}.partial"
    rec.save(tmp)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    n = len(pb.t)
    times = rr.TimeColumn("t", duration=pb.t)
    for i, m in enumerate(meshes):
        entity = f"world/{m.group}/{m.owner}/{i}"
        rec.log(entity, rr.Mesh3D(vertex_positions=m.vertices, triangle_indices=m.faces, albedo_factor=(*m.color, 255)),
                static=True)
        poses = pb.poses[:, i]
        quats = np.array([_motion.quat_wxyz(p) for p in poses]).reshape(n, 4)
        rec.send_columns(
            entity,
            indexes=[times],
            columns=rr.Transform3D.columns(
                translation=poses[:, :3, 3], quaternion=quats[:, [1, 2, 3, 0]]
            ),
        )
    rec.send_columns("world/object_joints", indexes=[times],
                     columns=rr.Scalars.columns(scalars=pb.rho[:, 0] if pb.rho.shape[1] else np.zeros(n)))
    if grasps is not None:
        poses, contact = _motion.grasp_frames(scene, grasps, pb.rho[0])
        colors = np.where(contact[:, None], np.array([[255, 140, 0]]), np.array([[60, 120, 255]])).astype(np.uint8)
        rec.log("world/grasps", rr.Points3D(poses[:, :3, 3], colors=colors, radii=0.003), static=True)
    rec.flush()
    rec.disconnect()
    os.replace(tmp, path)
    return {"path": path, "frames": n, "shapes": len(meshes), "duration": float(pb.t[-1])}
