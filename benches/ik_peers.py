#!/usr/bin/env python3
"""IK side by side: cage, pybullet's calculateInverseKinematics and pinocchio's CLIK loop on
the same 1,000 random reachable poses of example-robot-data's UR5 and Panda (same URDFs).

Run from the repository root after ./scripts/test (which builds the wheel into .venv):
    .venv/bin/python benches/ik_peers.py
It installs pybullet into the environment if missing. Success means the returned
configuration is within the joint limits and FK (cage's, checked against pinocchio by the test
suite) puts the tip within 1e-6 m and 1e-6 rad of the target (cage's own tolerance); a loose
column counts 1e-3 m / 1e-2 rad. Times are wall-clock means per pose on one thread.
"""
import os
import subprocess
import sys
import sysconfig
import time

os.environ.setdefault("RAYON_NUM_THREADS", "1")
try:
    import pybullet as p
except ImportError:
    subprocess.check_call([sys.executable, "-m", "pip", "install", "--quiet", "pybullet==3.2.7"])
    import pybullet as p
import numpy as np
import pinocchio as pin

import cage

SHARE = os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "share")
ROBOTS = [
    ("UR5 (6-DOF)", "ur_description/urdf/ur5_robot.urdf", "world", "tool0"),
    ("Panda (7-DOF)", "panda_description/urdf/panda.urdf", "panda_link0", "panda_hand"),
]
N = 1000


def errors(robot, q, target):
    tip = robot.tip_pose(q)
    dp = np.linalg.norm(tip[:3, 3] - target[:3, 3])
    dr = np.linalg.norm(pin.log3(tip[:3, :3].T @ target[:3, :3]))
    return dp, dr


def score(robot, qs, targets, ok_mask):
    lim = robot.limits
    strict = loose = 0
    for q, t, ok in zip(qs, targets, ok_mask):
        if not ok or np.any(np.isnan(q)) or np.any(q < lim[:, 0] - 1e-9) or np.any(q > lim[:, 1] + 1e-9):
            continue
        dp, dr = errors(robot, q, t)
        strict += dp < 1e-6 and dr < 1e-6
        loose += dp < 1e-3 and dr < 1e-2
    return 100.0 * strict / len(qs), 100.0 * loose / len(qs)


def main():
    rows = []
    for label, rel, base, tip in ROBOTS:
        urdf = os.path.join(SHARE, "example-robot-data", "robots", rel)
        robot = cage.RobotModel.from_urdf(urdf, base_link=base, tip_link=tip, package_paths=[SHARE])
        rng = np.random.default_rng(7)
        lim = robot.limits
        qs = rng.uniform(lim[:, 0], lim[:, 1], size=(N, robot.dof))
        targets = robot.fk_batch(qs)[:, robot.link_names.index(tip)]
        mid = lim.mean(axis=1)

        # cage: one thread, the whole batch (no Python in the loop).
        t0 = time.perf_counter()
        sol, ok = robot.ik_near_batch(targets, mid)
        dt = (time.perf_counter() - t0) / N
        rows.append((label, f"cage ({robot.ik_solver})", *score(robot, sol, targets, ok), dt))

        # pybullet: the same URDF, the same seed as rest pose, its limits enabled.
        cid = p.connect(p.DIRECT)
        body = p.loadURDF(urdf, useFixedBase=True, physicsClientId=cid)
        names = robot.joint_names
        index = {p.getJointInfo(body, j, physicsClientId=cid)[1].decode(): j for j in range(p.getNumJoints(body, physicsClientId=cid))}
        link_index = {p.getJointInfo(body, j, physicsClientId=cid)[12].decode(): j for j in range(p.getNumJoints(body, physicsClientId=cid))}
        movable = [j for j in range(p.getNumJoints(body, physicsClientId=cid)) if p.getJointInfo(body, j, physicsClientId=cid)[2] != p.JOINT_FIXED]
        mov_names = [p.getJointInfo(body, j, physicsClientId=cid)[1].decode() for j in movable]
        lo = [p.getJointInfo(body, j, physicsClientId=cid)[8] for j in movable]
        hi = [p.getJointInfo(body, j, physicsClientId=cid)[9] for j in movable]
        rest = [float(mid[names.index(n)]) if n in names else 0.0 for n in mov_names]
        for mode in ("plain", "null space (limits)"):
            out = np.full((N, robot.dof), np.nan)
            t0 = time.perf_counter()
            for i in range(N):
                for j, v in zip(movable, rest):
                    p.resetJointState(body, j, v, physicsClientId=cid)
                t = targets[i]
                quat = pin.Quaternion(t[:3, :3]).coeffs()  # x, y, z, w: pybullet's order
                extra = {} if mode == "plain" else dict(lowerLimits=lo, upperLimits=hi, jointRanges=[h - l for l, h in zip(lo, hi)], restPoses=rest)
                r = p.calculateInverseKinematics(body, link_index[tip], t[:3, 3].tolist(), quat.tolist(),
                                                 maxNumIterations=200, residualThreshold=1e-9, physicsClientId=cid, **extra)
                vals = dict(zip(mov_names, r))
                out[i] = [vals[n] for n in names]
            dt = (time.perf_counter() - t0) / N
            rows.append((label, f"pybullet, {mode}", *score(robot, out, targets, np.ones(N, bool)), dt))
        p.disconnect(cid)
        del index

        # pinocchio: the CLIK loop of its documentation (damped pseudo-inverse, from the seed).
        model = pin.buildModelFromUrdf(urdf)
        data = model.createData()
        fid = model.getFrameId(tip, pin.BODY)
        out = np.full((N, robot.dof), np.nan)
        okp = np.zeros(N, bool)
        t0 = time.perf_counter()
        for i in range(N):
            oMdes = pin.SE3(targets[i][:3, :3], targets[i][:3, 3])
            q = pin.neutral(model)
            for jid in range(1, model.njoints):
                nm = model.names[jid]
                if nm in names:
                    q[model.joints[jid].idx_q] = mid[names.index(nm)]
            for _ in range(1000):
                pin.framesForwardKinematics(model, data, q)
                iMd = data.oMf[fid].actInv(oMdes)
                err = pin.log(iMd).vector
                if np.linalg.norm(err) < 1e-7:
                    okp[i] = True
                    break
                J = pin.computeFrameJacobian(model, data, q, fid)
                J = -np.dot(pin.Jlog6(iMd.inverse()), J)
                v = -J.T.dot(np.linalg.solve(J.dot(J.T) + 1e-12 * np.eye(6), err))
                q = pin.integrate(model, q, v * 0.1)
            vals = {model.names[jid]: q[model.joints[jid].idx_q] for jid in range(1, model.njoints)}
            out[i] = [vals[n] for n in names]
        dt = (time.perf_counter() - t0) / N
        rows.append((label, "pinocchio CLIK (Python loop)", *score(robot, out, targets, okp), dt))

    print(f"{N} random reachable poses per robot, seed at the middle of the joint ranges, one thread.\n")
    print("| robot | solver | success (1e-6 m, 1e-6 rad, in limits) | success (1e-3 m, 1e-2 rad) | mean time |")
    print("|---|---|---|---|---|")
    for label, solver, strict, loose, dt in rows:
        print(f"| {label} | {solver} | {strict:.1f}% | {loose:.1f}% | {dt * 1e6:.0f} µs |")


if __name__ == "__main__":
    main()
