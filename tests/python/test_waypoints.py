"""Two-joint tasks along waypoints from Python: the bundled lever door planned by every
planner with the object on its path; the same task built in memory with `via=`; bad
waypoints named."""
import json
import math

import numpy as np
import pytest

import cage
from conftest import REPO, scene_path


def on_polyline(points, rho, tol=1e-9):
    best = math.inf
    for a, b in zip(points[:-1], points[1:]):
        ab = b - a
        t = np.clip(np.dot(rho - a, ab) / np.dot(ab, ab), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(a + t * ab - rho)))
    return best <= tol


@pytest.fixture(scope="module")
def lever():
    s = cage.Scene.load(scene_path("panda-lever-door"))
    return s, cage.GraspSet.load(s, scene_path("panda-lever-door").with_suffix(".grasps.json"))


@pytest.mark.parametrize("planner", ["discrete", "randomized", "fixed"])
def test_every_planner_turns_the_lever_then_opens_the_door(lever, planner):
    s, g = lever
    assert s.waypoints.shape == (3, 2)
    assert np.array_equal(s.waypoints, [[0.0, 0.0], [0.7, 0.0], [0.7, 0.6]])
    assert s.object_joint_names == ["door_lever", "door_hinge"]
    r = cage.plan(s, g, planner=planner, seed=1)
    assert r.solved and r.valid is True, r.reason
    assert r.rho.shape == (len(r), 2)
    assert np.array_equal(r.rho[0], s.start) and np.array_equal(r.rho[-1], s.goal)
    assert all(on_polyline(s.waypoints, rho) for rho in r.rho)
    corner = [i for i, rho in enumerate(r.rho) if np.array_equal(rho, [0.7, 0.0])]
    assert len(corner) == 1
    assert np.all(r.rho[: corner[0], 1] == 0.0), "the door waits for the lever"


def test_a_plan_off_the_path_fails_validation(lever, tmp_path):
    s, g = lever
    r = cage.plan(s, g, planner="discrete")
    assert r.validate(g) == []
    f = tmp_path / "plan.json"
    r.save(f)
    d = json.loads(f.read_text())
    i = next(i for i, x in enumerate(d["rho"]) if x == [0.7, 0.0])
    d["rho"][i - 1] = [0.65, 0.02]
    f.write_text(json.dumps(d))
    fails = cage.Plan.load(s, f).validate(g)
    assert any(x["kind"] == "off_path" and x["step"] == i - 1 for x in fails), fails


def lever_models(**extra):
    robot = cage.RobotModel.from_urdf(
        REPO / "assets/robots/panda/panda.urdf", base_link="panda_link0",
        tip_link="panda_grasp", preshape={"panda_finger_joint1": 0.0175})
    obj = cage.ObjectModel.from_urdf(
        REPO / "assets/objects/lever_cupboard.urdf", joints=["door_lever", "door_hinge"],
        handle_link="lever", pose=np.array([[-1.0, 0, 0, 0.7], [0, -1.0, 0, 0],
                                            [0, 0, 1.0, 0], [0, 0, 0, 1.0]]))
    return robot, obj


def test_the_same_task_in_memory_with_via(lever):
    s, _ = lever
    robot, obj = lever_models()
    m = cage.Scene.from_models(robot, obj, start=[0.0, 0.0], goal=[0.7, 0.6],
                               via=[[0.7, 0.0]], seed_grasp=s.seed_grasp,
                               home=list(s.home), name="lever-in-memory")
    assert np.array_equal(m.waypoints, s.waypoints)
    g = cage.GraspSet.generate(m, seed=0)
    r = cage.plan(m, g, planner="discrete")
    assert r.solved and r.valid is True, r.reason


def test_bad_waypoints_are_named():
    robot, obj = lever_models()
    with pytest.raises(cage.CageError, match=r"task.waypoints\[1\].*door_lever"):
        cage.Scene.from_models(robot, obj, start=[0.0, 0.0], goal=[0.7, 0.6],
                               via=[[0.9, 0.0]], seed_grasp=np.eye(4))
    with pytest.raises(cage.CageError, match=r"task.waypoints\[1\]"):
        cage.Scene.from_models(robot, obj, start=[0.0, 0.0], goal=[0.7, 0.6],
                               via=[[0.7]], seed_grasp=np.eye(4))
