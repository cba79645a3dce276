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
