"""Collision verdicts against coal (exact primitives) on 2,000 random configurations of the
WAM-easy and Manus door scenes. cage supplies the shapes (URDF convention) and its
allowed-collision matrix; coal decides independently which of the remaining pairs touch.
Configurations within 1 mm of touching are excluded; outside that band the verdicts must
agree on every configuration."""
import numpy as np
import coal
import pytest

import cage
from conftest import scene_path

N = 2000
BAND = 1e-3


def coal_geometry(s):
    kind = s["kind"]
    if kind == "box":
        h = s["half_extents"]
        return coal.Box(2 * h[0], 2 * h[1], 2 * h[2])
    if kind == "cylinder":
        return coal.Cylinder(s["radius"], s["length"])
    if kind == "capsule":
        return coal.Capsule(s["radius"], s["length"])
    if kind == "sphere":
        return coal.Sphere(s["radius"])
    if kind == "convex":
        pts = np.asarray(s["vertices"], float)
        tris = [coal.Triangle(*map(int, f)) for f in s["faces"]]
        return coal.Convex(coal.StdVec_Vec3s(list(pts)), coal.StdVec_Triangle(tris))
    raise AssertionError(f"shape kind {kind} not handled by the peer test")


def coal_verdict(scene, q, rho, allowed_self, allowed_user):
    shapes = scene.shapes(q, rho)
    objs = []
    for s in shapes:
        p = s["pose"]
        objs.append(coal.CollisionObject(coal_geometry(s), coal.Transform3s(p[:3, :3], p[:3, 3])))
    robot = [i for i, s in enumerate(shapes) if s["group"] == "robot"]
    other = [i for i, s in enumerate(shapes) if s["group"] != "robot"]
    pairs = []
    for a_i, a in enumerate(robot):
        for b in robot[a_i + 1:]:
            la, lb = shapes[a]["owner"], shapes[b]["owner"]
            if la != lb and frozenset((la, lb)) not in allowed_self:
                pairs.append((a, b))
        for b in other:
            if (shapes[a]["owner"], shapes[b]["owner"]) not in allowed_user:
                pairs.append((a, b))
    min_abs = np.inf
    hit = False
    for a, b in pairs:
        d = coal.distance(objs[a], objs[b], coal.DistanceRequest(), coal.DistanceResult())
        min_abs = min(min_abs, abs(d))
        hit |= d < 0.0
    return hit, min_abs


@pytest.mark.parametrize("name", ["wam-easy", "manus-door"])
def test_collision_verdicts_agree_with_coal(name):
    scene = cage.Scene.load(scene_path(name))
    assert scene.margin == 0.0
    allowed_self = {frozenset((a, b)) for a, b, _ in scene.allowed_pairs}
    allowed_user = set(scene.user_allowed_pairs)
    rng = np.random.default_rng(99)
    lim = scene.robot.limits
    lo, hi = float(scene.start[0]), float(scene.goal[0])
    agree = disagree = in_band = colliding = 0
    mismatches = []
    for _ in range(N):
        q = rng.uniform(lim[:, 0], lim[:, 1])
        rho = np.array([rng.uniform(lo, hi)])
        ours = scene.in_collision(q, rho)
        theirs, min_abs = coal_verdict(scene, q, rho, allowed_self, allowed_user)
        if min_abs < BAND:
            in_band += 1
            continue
        colliding += theirs
        if ours == theirs:
            agree += 1
        else:
            disagree += 1
            mismatches.append((q.tolist(), rho.tolist(), ours, theirs))
    total = agree + disagree
    print(f"{name}: {total} configurations outside the 1 mm band ({in_band} inside), "
          f"{colliding} colliding, agreement {agree}/{total} = {100.0 * agree / total:.2f}%")
    # The sample must exercise both verdicts for the comparison to mean anything.
    assert 0.1 * total < colliding < 0.9 * total, colliding
    assert disagree == 0, mismatches[:3]


@pytest.mark.parametrize("robot", ["UR5", "Panda"])
def test_mesh_robot_verdicts_agree_with_pinocchio_and_coal(robot):
    """example-robot-data's meshes as convex hulls (cage's hill-climbing support points and
    bounding capsules on cage's side; pinocchio's geometry model and coal on the other),
    12 boxes, 400 random configurations: the side-by-side bench's setup, as a test."""
    import sys

    import pinocchio as pin
    from conftest import REPO

    sys.path.insert(0, str(REPO / "benches" / "peers"))
    import collision_pinocchio as peer

    label, rel, base, tip = next(r for r in peer.ROBOTS if r[0] == robot)
    urdf = peer.SHARE / "example-robot-data" / "robots" / rel
    rng = np.random.default_rng(11)
    obstacles = peer.boxes(rng)
    scene = peer.cage_scene(urdf, base, tip, obstacles)
    model, gm, to_pin, _ = peer.pinocchio_side(urdf, scene, obstacles)
    data, gd = model.createData(), pin.GeometryData(gm)
    lim = scene.robot.limits
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(400, len(lim)))
    ours = scene.in_collision_batch(qs)
    compared = colliding = 0
    for q, o in zip(qs, ours):
        pq = to_pin(q)
        pin.computeDistances(model, data, gm, gd, pq)
        if min(abs(r.min_distance) for r in gd.distanceResults) < BAND:
            continue
        theirs = pin.computeCollisions(model, data, gm, gd, pq, True)
        assert bool(o) == bool(theirs), (robot, q.tolist(), bool(o), bool(theirs))
        compared += 1
        colliding += bool(theirs)
    assert compared > 300 and 0.1 * compared < colliding < 0.9 * compared, (compared, colliding)
