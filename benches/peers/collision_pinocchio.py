#!/usr/bin/env python3
"""Whole-robot collision checks side by side: cage against pinocchio + coal.

Same URDFs (example-robot-data's UR5 and Panda, collision meshes as convex hulls), the same
12 boxes, the same 1,000 random configurations. Both sides check the same pairs: every robot
link against every box, and the robot's link pairs that cage's allowed-collision matrix does
not allow. Each is a boolean "is anything in collision?", stopping at the first contact:

- cage: `Scene.in_collision_batch` (one call for all configurations; per configuration the
  forward kinematics, the shapes' poses and the pair tests), and `Scene.in_collision` per
  configuration from Python for the call overhead;
- pinocchio + coal: `pin.computeCollisions(model, data, geom_model, geom_data, q, True)`
  per configuration (forward kinematics, geometry placements, the pairs until one collides).

Verdicts are compared outside a 1 mm band: a configuration whose closest pair is within
1 mm of touching (coal's distance over the same pairs) is counted, not compared.

cage's self-collision maps learn from the configurations they are asked about (a cell of a
self pair's joints where the pair collided is tested first, and one proven to collide is
answered at once), and pinocchio + coal keep nothing between calls. So every timed pass of
cage runs on a scene built afresh, which has seen none of the configurations; the same
configurations asked again of a scene that has seen them are timed apart ("again").

Run from the repository root after ./scripts/test (which builds the wheel into .venv):
    taskset -c 1 .venv/bin/python benches/peers/collision_pinocchio.py [--n 1000]
One thread on each side (RAYON_NUM_THREADS=1). Times are the median of 5 repetitions of the
whole set, per configuration.
"""
import argparse
import os
import sysconfig
import time
from pathlib import Path

os.environ.setdefault("RAYON_NUM_THREADS", "1")
import coal
import numpy as np
import pinocchio as pin

import cage

SHARE = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share"
ROBOTS = [
    ("UR5", "ur_description/urdf/ur5_robot.urdf", "world", "tool0"),
    ("Panda", "panda_description/urdf/panda.urdf", "panda_link0", "panda_hand"),
]
BAND = 1e-3
REPEATS = 5


def boxes(rng, n=12):
    """n boxes of 8-25 cm in a shell 0.3-0.8 m around the base, 0-0.9 m up."""
    out = []
    for i in range(n):
        r, a = rng.uniform(0.3, 0.8), rng.uniform(-np.pi, np.pi)
        pose = np.eye(4)
        pose[:3, :3] = pin.rpy.rpyToMatrix(0.0, 0.0, rng.uniform(-np.pi, np.pi))
        pose[:3, 3] = [r * np.cos(a), r * np.sin(a), rng.uniform(0.0, 0.9)]
        out.append({"name": f"box{i}", "pose": pose, "box": list(rng.uniform(0.08, 0.25, 3))})
    return out


def cage_scene(urdf, base, tip, obstacles):
    robot = cage.RobotModel.from_urdf(urdf, base_link=base, tip_link=tip, package_paths=[SHARE])
    # cage's scenes hold an articulated object; the bundled drawer stands 20 m away, where
    # the bounding-volume cull dismisses it.
    far = np.eye(4)
    far[0, 3] = 20.0
    drawer = cage.ObjectModel.from_urdf(
        cage.scenes.root() / "objects/drawer.urdf", joints=["drawer_slide"],
        handle_link="drawer_handle", pose=far)
    return cage.Scene.from_models(robot, drawer, start=[0.0], goal=[0.1], seed_grasp=np.eye(4),
                                  obstacles=obstacles, name="collision-bench")


def pinocchio_side(urdf, scene, obstacles):
    model = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.COLLISION, package_dirs=[str(SHARE)])
    q0 = scene.shapes(scene.home)
    links = {s["owner"] for s in q0 if s["group"] == "robot"}
    keep = [g for g in geom.geometryObjects if model.frames[g.parentFrame].name in links]
    gm = pin.GeometryModel()
    for g in keep:
        if isinstance(g.geometry, coal.BVHModelBase):
            # The convex hull (qhull), as cage's loader makes; `buildConvexRepresentation`
            # would keep the mesh's own triangles, not a hull.
            g.geometry.buildConvexHull(False, "Qt")
            g.geometry = g.geometry.convex
        gm.addGeometryObject(g)
    n_robot = len(keep)
    for o in obstacles:
        p = o["pose"]
        g = pin.GeometryObject(o["name"], 0, 0, pin.SE3(p[:3, :3], p[:3, 3]), coal.Box(*o["box"]))
        gm.addGeometryObject(g)
    allowed = {frozenset((a, b)) for a, b, _ in scene.allowed_pairs}
    owner = [model.frames[g.parentFrame].name for g in gm.geometryObjects[:n_robot]]
    for i in range(n_robot):
        for j in range(i + 1, n_robot):
            if owner[i] != owner[j] and frozenset((owner[i], owner[j])) not in allowed:
                gm.addCollisionPair(pin.CollisionPair(i, j))
        for k in range(n_robot, len(gm.geometryObjects)):
            gm.addCollisionPair(pin.CollisionPair(i, k))
    # cage's joints by name into pinocchio's q; the rest (the Panda's fingers) at cage's
    # frozen values.
    names = scene.robot.joint_names
    frozen = scene.robot.frozen_joints
    index = []
    for jid in range(1, model.njoints):
        nm = model.names[jid]
        index.append((model.joints[jid].idx_q, names.index(nm) if nm in names else None,
                      frozen.get(nm, 0.0)))
    def to_pin(q):
        out = pin.neutral(model)
        for iq, k, v in index:
            out[iq] = q[k] if k is not None else v
        return out
    return model, gm, to_pin, len(gm.collisionPairs)


def median_time(f, n, fresh=None):
    """Median over REPEATS of f's time per configuration; `fresh()` (untimed) makes f's
    argument anew for each repetition."""
    ts = []
    for _ in range(REPEATS):
        arg = fresh() if fresh else None
        t0 = time.perf_counter()
        f(arg) if fresh else f()
        ts.append((time.perf_counter() - t0) / n)
    return float(np.median(ts))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000)
    a = ap.parse_args()
    print(f"cage {cage.__version__}, pinocchio {pin.__version__}, coal {coal.__version__}; "
          f"{a.n} configurations, 12 boxes, one thread\n")
    print("| robot | pairs | colliding | in 1 mm band | verdicts agree | cage batch µs | cage per call µs | cage again µs | pinocchio + coal µs | ratio | free only: cage / pinocchio µs | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for label, rel, base, tip in ROBOTS:
        urdf = SHARE / "example-robot-data" / "robots" / rel
        rng = np.random.default_rng(7)
        obstacles = boxes(rng)
        scene = cage_scene(urdf, base, tip, obstacles)
        model, gm, to_pin, pairs = pinocchio_side(urdf, scene, obstacles)
        data, gd = model.createData(), pin.GeometryData(gm)
        lim = scene.robot.limits
        qs = rng.uniform(lim[:, 0], lim[:, 1], size=(a.n, len(lim)))
        pqs = [to_pin(q) for q in qs]

        ours = scene.in_collision_batch(qs)
        theirs = np.array([pin.computeCollisions(model, data, gm, gd, q, True) for q in pqs])
        band = np.zeros(a.n, bool)
        for i, q in enumerate(pqs):
            pin.computeDistances(model, data, gm, gd, q)
            band[i] = min(abs(r.min_distance) for r in gd.distanceResults) < BAND
        out = ~band
        agree = int(np.sum(ours[out] == theirs[out]))

        def new_scene():
            return cage_scene(urdf, base, tip, obstacles)

        t_batch = median_time(lambda s: s.in_collision_batch(qs), a.n, new_scene)
        t_call = median_time(lambda s: [s.in_collision(q) for q in qs], a.n, new_scene)
        # `scene` has answered every configuration of `qs` at least once.
        t_again = median_time(lambda: scene.in_collision_batch(qs), a.n)
        t_pin = median_time(lambda: [pin.computeCollisions(model, data, gm, gd, q, True) for q in pqs], a.n)
        # The collision-free configurations: every pair is tested, no early exit.
        free = ~theirs & ~ours
        fq, fp = qs[free], [q for q, f in zip(pqs, free) if f]
        f_cage = median_time(lambda s: s.in_collision_batch(fq), len(fq), new_scene)
        f_pin = median_time(lambda: [pin.computeCollisions(model, data, gm, gd, q, True) for q in fp], len(fp))
        print(f"| {label} | {pairs} | {int(theirs.sum())} | {int(band.sum())} | {agree} of {int(out.sum())} "
              f"| {t_batch * 1e6:.2f} | {t_call * 1e6:.2f} | {t_again * 1e6:.2f} | {t_pin * 1e6:.2f} | {t_pin / t_batch:.1f}× "
              f"| {f_cage * 1e6:.2f} / {f_pin * 1e6:.2f} | {f_pin / f_cage:.1f}× |")
        bad = np.flatnonzero(out & (ours != theirs))
        for i in bad[:5]:
            print(f"  disagreement at configuration {i}: cage {bool(ours[i])}, pinocchio {bool(theirs[i])}")


if __name__ == "__main__":
    main()
