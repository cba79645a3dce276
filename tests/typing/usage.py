"""A typed tour of the Python API, checked by `mypy --strict` in the test command (against
the package's stubs) and run by pytest (tests/python/test_typing.py) so it stays true."""
from __future__ import annotations

import pathlib

import numpy as np
import numpy.typing as npt

import cage

REPO = pathlib.Path(__file__).resolve().parents[2]


def tour() -> dict[str, object]:
    scene: cage.Scene = cage.Scene.load(REPO / "assets/scenes/manus-door.toml")
    robot: cage.RobotModel = scene.robot
    poses: npt.NDArray[np.float64] = robot.fk(scene.home)
    grasps: cage.GraspSet = cage.GraspSet.load(scene, REPO / "assets/scenes/manus-door.grasps.json")
    result: cage.Plan = cage.plan(scene, grasps, planner="discrete", seed=0, time_limit=2.0)
    status: str = result.status
    q: npt.NDArray[np.float64] = result.q
    caged: dict[str, object] = scene.cage_test(grasps.poses[0])
    best: list[dict[str, object]] = cage.place(scene, grasps, grid=(2, 2, 1), time_limit=0.5)
    try:
        cage.Scene.load(REPO / "no-such-scene.toml")
    except cage.CageIOError as e:
        missing = str(e)
    return {"links": poses.shape[0], "status": status, "steps": q.shape[0],
            "caged": caged["caged"], "placements": len(best), "missing": missing}


if __name__ == "__main__":
    print(tour())
