"""Inverse kinematics from Python: round trips on example-robot-data's UR5 and Panda
(10,000 random in-limit configurations each), batches equal to single calls, scene-level
(world-frame, collision-aware) calls, and bad input."""
import numpy as np
import pytest

import cage
from conftest import scene_path

N = 10_000


def round_trip(robot, n, rng):
    lim = robot.limits
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(n, robot.dof))
    poses = robot.fk_batch(qs)[:, robot.link_names.index(robot.tip_link)]
    mid = lim.mean(axis=1)
    sol, ok = robot.ik_near_batch(poses, mid)
    got = robot.fk_batch(np.where(ok[:, None], sol, mid))[:, robot.link_names.index(robot.tip_link)]
    pos_err = np.linalg.norm(got[ok, :3, 3] - poses[ok, :3, 3], axis=1)
    assert np.all(sol[ok] >= lim[:, 0] - 1e-12) and np.all(sol[ok] <= lim[:, 1] + 1e-12)
    assert np.all(np.isnan(sol[~ok]))
    return ok.mean(), pos_err.max(initial=0.0)


@pytest.mark.parametrize(
    "rel, tip, bar",
    [("ur_description/urdf/ur5_robot.urdf", "tool0", 0.999), ("panda_description/urdf/panda.urdf", "panda_hand", 0.997)],
)
def test_example_robot_data_round_trip(share, rel, tip, bar):
    urdf = share / "example-robot-data" / "robots" / rel
    root = "world" if "ur5" in rel else "panda_link0"
    robot = cage.RobotModel.from_urdf(urdf, base_link=root, tip_link=tip, package_paths=[share])
    rate, worst = round_trip(robot, N, np.random.default_rng(5))
    print(f"{rel} ({robot.ik_solver} IK): {100 * rate:.2f}% of {N}, worst position error {worst:.1e} m")
    assert rate >= bar and worst < 1e-5


def test_batch_equals_single_and_all_contains_near():
    s = cage.Scene.load(scene_path("puma-cupboard"))
    r = s.robot
    assert r.ik_solver == "analytic" and r.ik_free_joints == []
    rng = np.random.default_rng(3)
    qs = rng.uniform(r.limits[:, 0], r.limits[:, 1], size=(20, 6))
    poses = r.fk_batch(qs)[:, r.link_names.index(r.tip_link)]
    sol, ok = r.ik_near_batch(poses, qs)
    assert ok.all()
    for i in range(20):
        single = r.ik_near(poses[i], qs[i])
        assert single and single.solved
        np.testing.assert_array_equal(single.q, sol[i])
        np.testing.assert_allclose(single.q, qs[i], atol=1e-6)  # seeded at the answer: finds it
        all_i = r.ik_all(poses[i])
        assert all_i.shape[1] == 6 and 1 <= len(all_i) <= 16
        assert np.min(np.abs(all_i - sol[i]).max(axis=1)) < 1e-9
    lists = r.ik_all_batch(poses[:5])
    for i in range(5):
        np.testing.assert_array_equal(lists[i], r.ik_all(poses[i]))


def test_scene_level_ik_is_world_frame_and_collision_aware():
    # WAM-harder at the start: some arm configurations reaching the seed grasp hit the wall,
    # the counter or the cabinet, some do not.
    s = cage.Scene.load(scene_path("wam-harder"))
    target = s.seed_grasp_in_world()
    free = s.ik_all(target, collision_free=True)
    every = s.ik_all(target)
    assert 0 < len(free) < len(every)
    for q in free:
        assert not s.in_collision(q)
    for q in every[:40]:
        if not any(np.array_equal(q, f) for f in free):
            assert s.in_collision(q)
        np.testing.assert_allclose(s.robot.fk(q, s.base_pose)[s.robot.link_names.index(s.robot.tip_link)], target, atol=1e-9)
    near = s.ik_near(target, collision_free=True)
    assert near.solved and not s.in_collision(near.q)
    assert s.robot.ik_solver == "analytic" and s.robot.ik_free_joints == ["wam_joint3"]


def test_unreachable_and_bad_input():
    s = cage.Scene.load(scene_path("panda-drawer"))
    far = np.eye(4)
    far[0, 3] = 5.0
    r = s.ik_near(far)
    assert not r and r.q is None and r.position_error > 3.0
    assert s.ik_all(far).shape == (0, 7)
    bad = np.eye(4)
    bad[1, 3] = np.nan
    with pytest.raises(cage.InvalidValueError, match="NaN"):
        s.ik_near(bad)
    with pytest.raises(cage.InvalidValueError, match="expected 7"):
        s.robot.ik_near(np.eye(4), np.zeros(3))
    with pytest.raises(cage.InvalidValueError, match="rigid"):
        s.robot.ik_near(2 * np.eye(4), np.zeros(7))
    with pytest.raises(cage.InvalidValueError, match="numeric"):
        cage.RobotModel.from_urdf(scene_path("panda-drawer").parent / "../robots/panda/panda.urdf", "panda_link0", "panda_grasp", solver="fast")
    with pytest.raises(cage.ModelError, match="no closed-form solver"):
        cage.RobotModel.from_urdf(scene_path("panda-drawer").parent / "../robots/panda/panda.urdf", "panda_link0", "panda_grasp", solver="analytic")
