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


def tour_of_playback() -> dict[str, object]:
    """The viewer's and recorder's inputs, and the bundled scenes (no server started here)."""
    scene: cage.Scene = cage.scenes.load("manus-door")
    names: list[str] = cage.scenes.names()
    result: cage.Plan = cage.plan(scene, planner="discrete")
    motion: dict[str, object] = cage.motion(scene, result)
    poses: npt.NDArray[np.float64] = scene.shape_poses(result.q, result.rho, result.base)
    text: str = cage.GraspSet.load(scene, cage.scenes.path("manus-door").with_suffix(".grasps.json")).to_json()
    back: cage.GraspSet = cage.GraspSet.from_json(scene, text)
    return {"names": names, "kind": motion["kind"], "frames": poses.shape[0], "grasps": len(back)}
