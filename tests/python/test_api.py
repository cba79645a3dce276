"""The Python face: shapes, batches equal to single calls, the GIL released, pictures."""
import threading
import time

import numpy as np
import pytest

import cage
from conftest import SCENE_NAMES, scene_path


@pytest.fixture(scope="module")
def wam():
    return cage.Scene.load(scene_path("wam-easy"))


def test_scene_properties(wam):
    r = wam.robot
    assert r.dof == 7 and len(r.joint_names) == 7
    assert r.limits.shape == (7, 2) and np.all(r.limits[:, 0] < r.limits[:, 1])
    assert r.tip_link == "bh_grasp" and "bh_finger3_distal" in r.hand_links
    assert wam.object_joint_names == ["right_door_hinge"]
    np.testing.assert_allclose(wam.object_range, [[0.0, np.pi / 2]])
    assert wam.seed_grasp.shape == (4, 4)
    assert wam.start.shape == (1,) and wam.goal[0] == pytest.approx(np.pi / 2)


def test_fk_shapes_and_batch_equals_single(wam):
    r = wam.robot
    rng = np.random.default_rng(0)
    qs = rng.uniform(r.limits[:, 0], r.limits[:, 1], size=(25, r.dof))
    batch = r.fk_batch(qs)
    assert batch.shape == (25, len(r.link_names), 4, 4)
    for i in range(25):
        np.testing.assert_array_equal(batch[i], r.fk(qs[i]))
        np.testing.assert_array_equal(batch[i, r.link_names.index(r.tip_link)], r.tip_pose(qs[i]))
    base = np.eye(4)
    base[:3, 3] = [1.0, 2.0, 3.0]
    moved = r.fk(qs[0], base)
    np.testing.assert_allclose(moved[:, :3, 3], batch[0, :, :3, 3] + [1.0, 2.0, 3.0], atol=1e-12)
    assert r.jacobian(qs[0]).shape == (6, 7)


def test_collision_batch_equals_single(wam):
    rng = np.random.default_rng(1)
    lim = wam.robot.limits
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(200, 7))
    batch = wam.in_collision_batch(qs)
    single = np.array([wam.in_collision(q) for q in qs])
    np.testing.assert_array_equal(batch, single)
    assert 0 < batch.sum() < len(batch)
    hit = qs[np.argmax(batch)]
    report = wam.collision_report(hit)
    assert report and {"a", "b", "a_group", "b_group", "distance"} <= set(report[0])
    assert report[0]["distance"] <= 0.0


def test_tip_blocked_poses_leave_the_arm_in_collision():
    """A tip pose called blocked (the wrist or hand deep in a wall) has no free arm: at
    random configurations of WAM-harder, every one whose tip pose is blocked collides."""
    s = cage.Scene.load(scene_path("wam-harder"))
    rng = np.random.default_rng(3)
    lim = s.robot.limits
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(3000, s.robot.dof))
    blocked = [q for q in qs if s.tip_blocked(s.base_pose @ s.robot.tip_pose(q))]
    assert len(blocked) >= 20
    assert all(s.in_collision(q) for q in blocked)
    assert not s.tip_blocked(s.seed_grasp_in_world())


def test_batch_work_releases_the_gil(wam):
    qs = np.zeros((400_000, 7))
    done = threading.Event()

    def work():
        wam.robot.fk_batch(qs)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0)
    t.join()
    # With the GIL held for the whole batch this loop could not run in the meantime.
    assert ticks > 100, ticks


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_check_summary(name):
    s = cage.Scene.load(scene_path(name))
    c = s.check()
    assert c["home"]["in_collision"] is False
    assert c["seed_grasp"]["clearance"] > 0
    assert c["robot"]["dof"] == s.robot.dof


def test_render(tmp_path, wam):
    out = tmp_path / "wam.png"
    wam.render(out, seed=True)
    assert out.read_bytes()[1:4] == b"PNG"
    svg = tmp_path / "wam.svg"
    wam.render(svg, rho=np.array([0.8]), view="top")
    assert svg.read_text().startswith("<svg")


def test_quaternion_order_is_wxyz():
    m = np.eye(4)
    m[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # 90 deg about x
    xyz, q = cage.matrix_to_xyz_quat_wxyz(m)
    np.testing.assert_allclose(q, [np.sqrt(0.5), np.sqrt(0.5), 0, 0], atol=1e-12)
