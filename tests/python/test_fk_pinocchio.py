"""Forward kinematics against pinocchio: every asset robot and example-robot-data's UR5 and
Panda (their meshes resolved through package://), 1,000 random configurations each, every
link within 1e-9 m and 1e-9 rad."""
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import cage
from conftest import SCENE_NAMES, scene_path

N = 1000
TOL = 1e-9


def urdf_root_and_mimics(path):
    root = ET.parse(path).getroot()
    children = {j.find("child").get("link") for j in root.findall("joint")}
    links = [l.get("name") for l in root.findall("link")]
    roots = [l for l in links if l not in children]
    mimics = {}
    for j in root.findall("joint"):
        m = j.find("mimic")
        if m is not None:
            mimics[j.get("name")] = (m.get("joint"), float(m.get("multiplier", 1.0)), float(m.get("offset", 0.0)))
    return roots[0], mimics


def pin_q(model, values):
    """A pinocchio configuration from joint values by name (continuous joints as cos/sin)."""
    q = pin.neutral(model)
    for jid in range(1, model.njoints):
        name = model.names[jid]
        j = model.joints[jid]
        v = values[name]
        if j.nq == 1:
            q[j.idx_q] = v
        elif j.nq == 2:
            q[j.idx_q], q[j.idx_q + 1] = np.cos(v), np.sin(v)
        else:
            raise AssertionError(f"unexpected joint {name} with nq={j.nq}")
    return q


def compare(robot: cage.RobotModel, urdf_path, label):
    pm = pin.buildModelFromUrdf(str(urdf_path))
    pd = pm.createData()
    _, mimics = urdf_root_and_mimics(urdf_path)
    frozen = robot.frozen_joints
    # cage derives mimic values itself; check that against the URDF's own numbers.
    for name, (leader, mult, off) in mimics.items():
        if name in frozen and leader in frozen:
            assert abs(frozen[name] - (mult * frozen[leader] + off)) < 1e-12, name
    rng = np.random.default_rng(1234)
    lim = robot.limits
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(N, robot.dof))
    ours = robot.fk_batch(qs)
    names = robot.link_names
    frame_ids = [pm.getFrameId(n, pin.BODY) for n in names]
    assert all(f < pm.nframes for f in frame_ids), "a link has no pinocchio frame"
    worst_t = worst_r = 0.0
    for i in range(N):
        values = dict(frozen)
        values.update(zip(robot.joint_names, qs[i]))
        pin.framesForwardKinematics(pm, pd, pin_q(pm, values))
        for k, fid in enumerate(frame_ids):
            M = pd.oMf[fid]
            worst_t = max(worst_t, float(np.abs(ours[i, k, :3, 3] - M.translation).max()))
            worst_r = max(worst_r, float(np.linalg.norm(pin.log3(ours[i, k, :3, :3].T @ M.rotation))))
    print(f"{label}: {N} configurations x {len(names)} links, worst translation {worst_t:.2e} m, rotation {worst_r:.2e} rad")
    assert worst_t < TOL and worst_r < TOL, (label, worst_t, worst_r)


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_asset_robots_match_pinocchio(name):
    scene = cage.Scene.load(scene_path(name))
    urdf = scene.check()["robot"]["urdf"]
    compare(scene.robot, urdf, name)


@pytest.mark.parametrize(
    "rel, tip",
    [
        ("ur_description/urdf/ur5_robot.urdf", "tool0"),
        ("panda_description/urdf/panda.urdf", "panda_hand"),
    ],
)
def test_example_robot_data_matches_pinocchio(share, rel, tip):
    urdf = share / "example-robot-data" / "robots" / rel
    root, _ = urdf_root_and_mimics(urdf)
    robot = cage.RobotModel.from_urdf(urdf, base_link=root, tip_link=tip, package_paths=[share])
    assert robot.dof in (6, 7)
    compare(robot, urdf, rel)


def test_package_paths_are_needed_and_named(share):
    urdf = share / "example-robot-data" / "robots" / "ur_description/urdf/ur5_robot.urdf"
    with pytest.raises(cage.MeshError, match="example-robot-data"):
        cage.RobotModel.from_urdf(urdf, base_link="world", tip_link="tool0")
