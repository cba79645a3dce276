"""The second engine: every bundled scene's discrete and randomized plans, played by
`cage.simulate` (rapier) and by MuJoCo on MJCF built here from the same files
(`mujoco_peer.py`), reach the goal in both, with final object values within 3° / 1 cm of each
other; the same plans from a base 10 cm farther from the handle fail in both."""

import math
import tomllib

import mujoco
import numpy as np
import pytest

import cage
import mujoco_peer as mp
from conftest import SCENE_NAMES, scene_path

# Agreement between the engines (the 3° / 1 cm) and success (cage's default 5° / 2 cm).
AGREE = {"revolute": math.radians(3.0), "prismatic": 0.01}
SUCCESS = {"revolute": math.radians(5.0), "prismatic": 0.02}


def kind(name: str) -> str:
    return "prismatic" if name == "panda-drawer" else "revolute"


def tolerance(name: str) -> float:
    return AGREE[kind(name)]


@pytest.mark.parametrize("name", SCENE_NAMES)
@pytest.mark.parametrize("planner", ["discrete", "randomized"])
def test_both_engines_open_the_object(name: str, planner: str) -> None:
    sc = cage.Scene.load(str(scene_path(name)))
    out = cage.simulate(sc, planner=planner)
    peer = mp.play(mp.build(scene_path(name), out["base"]), out["trajectory"])
    goal = np.asarray(out["goal"])
    assert out["success"], out["reason"]
    assert np.all(np.abs(peer["final_rho"] - goal) <= SUCCESS[kind(name)]), (peer, goal)
    assert np.all(np.abs(peer["final_rho"] - np.asarray(out["final_rho"])) <= tolerance(name))
    assert peer["max_lag"] < 0.25


def away_offset(name: str, base: list[float]) -> list[float]:
    """10 cm horizontally away from the handle, in the base's frame (x, y, yaw)."""
    peer = mp.build(scene_path(name), base)
    mujoco.mj_forward(peer.model, peer.data)
    handle = tomllib.loads(scene_path(name).read_text())["object"]["handle_link"]
    sc_handle = next(
        peer.model.body(i).name
        for i in range(peer.model.nbody)
        if peer.model.body(i).name == f"o/{handle}"
    )
    h = peer.data.body(sc_handle).xpos
    away = np.array([base[0] - h[0], base[1] - h[1]])
    away = 0.10 * away / np.linalg.norm(away)
    w, z = base[3], base[6]
    yaw = 2.0 * math.atan2(z, w)
    c, s = math.cos(yaw), math.sin(yaw)
    return [c * away[0] + s * away[1], -s * away[0] + c * away[1], 0.0]


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_both_engines_fail_ten_cm_farther(name: str) -> None:
    sc = cage.Scene.load(str(scene_path(name)))
    p = cage.plan(sc, planner="discrete")
    nominal = cage.simulate(sc, plan=p)
    far = cage.simulate(sc, plan=p, offset=away_offset(name, nominal["base"]))
    peer = mp.play(mp.build(scene_path(name), far["base"]), far["trajectory"])
    goal = np.asarray(far["goal"])
    assert not far["success"], far["reason"]
    assert np.any(np.abs(peer["final_rho"] - goal) > SUCCESS[kind(name)]), peer


def quat_of(m: np.ndarray) -> list[float]:
    """[x, y, z, qw, qx, qy, qz] of a 4x4 pose (a rotation about z and small tilts)."""
    r = m[:3, :3]
    w = math.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2.0
    x = (r[2, 1] - r[1, 2]) / (4.0 * w)
    y = (r[0, 2] - r[2, 0]) / (4.0 * w)
    z = (r[1, 0] - r[0, 1]) / (4.0 * w)
    return [float(m[0, 3]), float(m[1, 3]), float(m[2, 3]), w, x, y, z]


@pytest.mark.parametrize("name", [
    "wam-easy",
    # Known, not yet fixed (2026-12-22): in MuJoCo the drawer lags the closing hand by up to
    # 5 cm (the handle moves within the cage), the open hand's retreat then catches the
    # handle where the plan has it closed, and the drawer ends 3.4 cm open (cage's own
    # physics closes it: tests/sim.rs). Needs the clearance margin of issue 36 item 3.
    # Strict, so that the fix is noticed.
    pytest.param("panda-drawer", marks=pytest.mark.xfail(
        strict=True, reason="MuJoCo leaves the drawer 3.4 cm open after the close stage")),
])
def test_open_home_close_home_leaves_the_object_closed_in_mujoco(name: str) -> None:
    # The staged task a user would write, timed by cage and played in MuJoCo with the hand's
    # joints driven and every contact on: the object ends within 1° / 5 mm of closed.
    s = cage.Scene.load(str(scene_path(name)))
    g = cage.GraspSet.load(s, scene_path(name).with_suffix(".grasps.json"))
    stages = [{"kind": "open"}, {"kind": "move", "to": "home"},
              {"kind": "close"}, {"kind": "move", "to": "home"}]
    t = cage.task(s, s.home, g, stages=stages, planner="discrete", period=0.004)
    assert t["status"] == "solved" and t["valid"], (t["reason"], t["failures"])
    traj = t["trajectory"]
    assert traj["valid"], traj["failures"]
    peer = mp.play(mp.build(scene_path(name), quat_of(np.asarray(t["base"]))), traj)
    closed = {"revolute": math.radians(1.0), "prismatic": 0.005}[kind(name)]
    assert np.all(np.abs(peer["final_rho"] - np.asarray(s.start)) <= closed), peer
    assert peer["max_lag"] < 0.25, peer
