"""Scenes made in memory (no TOML file): a robot from `RobotModel.from_urdf`, an object from
`ObjectModel.from_urdf`, obstacles as dicts; grasps, every planner, the validator. And the
default hand of a URDF whose tip is a leaf frame beside the fingers."""
import math

import numpy as np
import pytest

import cage
from conftest import REPO


def pose(xyz, yaw=0.0):
    m = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    m[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    m[:3, 3] = xyz
    return m


def wam_cabinet(**extra):
    robot = cage.RobotModel.from_urdf(
        REPO / "assets/robots/wam/wam.urdf", base_link="wam_pedestal", tip_link="bh_grasp",
        preshape={"bh_finger1_joint": 0.5, "bh_finger2_joint": 0.5,
                  "bh_finger3_joint": 0.5, "bh_spread1": math.pi})
    cabinet = cage.ObjectModel.from_urdf(
        REPO / "assets/objects/cabinet.urdf", joints=["right_door_hinge"],
        handle_link="right_handle", pose=pose([0.9651, -0.52206, 0.75285], math.pi / 2))
    # The hook around the bar, palm towards the door: the wam-easy seed grasp.
    seed = cage.Scene.load(REPO / "assets/scenes/wam-easy.toml").seed_grasp
    obstacles = [{"name": "table", "box": [0.72, 0.46, 0.74],
                  "pose": pose([0.9651, -0.52206, 0.37])}] + extra.pop("obstacles", [])
    # The hook slides onto the bar as it is: its open shape is the preshape.
    hook = {"bh_finger1_joint": 0.5, "bh_finger2_joint": 0.5, "bh_finger3_joint": 0.5}
    return cage.Scene.from_models(robot, cabinet, start=[0.0], goal=[math.pi / 2],
                                  seed_grasp=seed, obstacles=obstacles, open_preshape=hook,
                                  base=pose([0.2, 0.3, 0.0]), name="wam-in-memory", **extra)


def test_plan_from_models_without_a_scene_file():
    s = wam_cabinet()
    assert s.name == "wam-in-memory"
    g = cage.GraspSet.generate(s, seed=0)
    # The same set as the bundled wam-easy scene's (same models, seed grasp and options).
    bundled = cage.GraspSet.load(cage.Scene.load(REPO / "assets/scenes/wam-easy.toml"),
                                 REPO / "assets/scenes/wam-easy.grasps.json")
    assert len(g) == len(bundled) and len(g.contact) == len(bundled.contact)
    for planner in ("discrete", "randomized", "fixed"):
        r = cage.plan(s, g, planner=planner, seed=0)
        assert r.status == "solved" and r.valid, (planner, r.reason)
        assert r.q.shape[1] == 7 and r.rho[0, 0] == 0.0


def test_an_obstacle_in_the_doors_swing_is_an_invalid_task():
    # A post where the handle passes half-way open (the seed grasp's tip is 3 cm from it).
    s0 = wam_cabinet()
    at = s0.seed_grasp_in_world(rho=np.array([math.pi / 4]))[:3, 3]
    post = {"name": "post", "box": [0.1, 0.1, 0.3], "pose": pose(at)}
    s = wam_cabinet(obstacles=[post])
    c = s.check()["task"]["collision"]
    assert c is not None and c["obstacle"] == "post" and 0.0 < c["rho"][0] < math.pi / 4
    assert s0.check()["task"]["collision"] is None
    g = cage.GraspSet.generate(s0, seed=0)
    for planner in ("discrete", "randomized", "fixed"):
        r = cage.plan(s, g, planner=planner)
        assert r.status == "invalid_task" and "post" in r.reason, (planner, r.reason)


def test_bad_models_give_clear_errors():
    robot = cage.RobotModel.from_urdf(
        REPO / "assets/robots/wam/wam.urdf", base_link="wam_pedestal", tip_link="bh_grasp")
    cabinet = cage.ObjectModel.from_urdf(
        REPO / "assets/objects/cabinet.urdf", joints=["right_door_hinge"], handle_link="right_handle")
    with pytest.raises(cage.InvalidValueError, match="task.goal"):
        cage.Scene.from_models(robot, cabinet, start=[0.0], goal=[9.0], seed_grasp=np.eye(4))
    with pytest.raises(cage.UnknownNameError, match="front_door"):
        cage.ObjectModel.from_urdf(REPO / "assets/objects/cabinet.urdf", joints=["front_door"],
                                   handle_link="right_handle")
    with pytest.raises(cage.InvalidValueError, match="exactly one of"):
        cage.Scene.from_models(robot, cabinet, start=[0.0], goal=[1.0], seed_grasp=np.eye(4),
                               obstacles=[{"name": "x", "box": [1, 1, 1], "sphere": 0.2}])
    with pytest.raises(cage.InvalidValueError, match="used twice"):
        cage.Scene.from_models(robot, cabinet, start=[0.0], goal=[1.0], seed_grasp=np.eye(4),
                               obstacles=[{"name": "x", "sphere": 0.1, "pose": pose([3, 0, 0])},
                                          {"name": "x", "sphere": 0.1, "pose": pose([4, 0, 0])}])
    # The clearance: 1 cm by default, in [0, 0.1] m, refused outside naming it and the value.
    s = cage.Scene.from_models(robot, cabinet, start=[0.0], goal=[1.0], seed_grasp=np.eye(4),
                               clearance=0.02)
    assert s.clearance == 0.02
    for bad in (-0.01, 0.2):
        with pytest.raises(cage.InvalidValueError, match=f"clearance.*{bad}"):
            cage.Scene.from_models(robot, cabinet, start=[0.0], goal=[1.0],
                                   seed_grasp=np.eye(4), clearance=bad)


def test_default_hand_of_example_robot_data_panda(share):
    urdf = share / "example-robot-data/robots/panda_description/urdf/panda.urdf"
    panda = cage.RobotModel.from_urdf(urdf, base_link="panda_link0", tip_link="panda_hand_tcp",
                                      package_paths=[share])
    # The tip is a leaf beside the fingers: the hand is the hand body, not the empty tip.
    assert set(panda.hand_links) >= {"panda_hand", "panda_hand_tcp", "panda_leftfinger",
                                     "panda_rightfinger"}
    assert "panda_link7" not in panda.hand_links
