"""Python arguments the Python way: a walk over every public function and method of cage.

For every parameter that is a count, a seed or an array, a bad value (a negative count, a
negative seed, NaN, a wrong shape, text where numbers belong) raises a cage.CageError
subclass whose message names the parameter. Array parameters take any sequence (lists,
tuples, int arrays), as np.asarray does. The walk reads the signatures from the module, so
a function added later is walked too (a parameter it cannot fill is a failure naming it).
"""
import inspect
import math

import numpy as np
import pytest

import cage

COUNTS = {"trials", "top", "size", "contact_size", "threads", "draws", "intervals", "preshapes", "max_expansions"}
SEEDS = {"seed"}
# Array parameters, with the expected number of dimensions.
ARRAYS = {
    "q": 1, "q_seed": 1, "q_start": 1, "rho": 1, "home": 1, "start": 1, "goal": 1,
    "qs": 2, "rhos": 2, "via": 2, "pose": 2, "grasp": 2, "seed_grasp": 2, "tip": 2, "m": 2, "waypoints": 2,
    "poses": 3,
}
# `base` takes a 4x4 pose (or, where a scene gives the height, (x, y, yaw)).
POSE_OR_XYYAW = {"base"}
# Functions that take none of the above, or only through other objects: not walked.
SKIP = {"record", "view", "run_shard", "motion"}


@pytest.fixture(scope="module")
def world():
    s = cage.scenes.load("manus-door")
    g = cage.GraspSet.load(s, cage.scenes.path("manus-door").with_suffix(".grasps.json"))
    dof = s.robot.dof
    good = {
        "scene": s, "grasps": g, "robot": s.robot, "path": cage.scenes.path("manus-door"),
        "q": s.home, "q_seed": s.home, "q_start": s.home, "rho": s.start, "qs": np.tile(s.home, (2, 1)),
        "rhos": np.tile(s.start, (2, 1)), "pose": s.seed_grasp_in_world(), "grasp": s.seed_grasp,
        "tip": s.seed_grasp_in_world(), "m": np.eye(4), "poses": np.tile(np.eye(4), (2, 1, 1)),
        "seeds": np.zeros(dof), "waypoints": np.array([[0.0, 0.0], [1.0, 1.0]]), "velocity": [1.0, 1.0],
        "acceleration": [1.0, 1.0], "text": "{}", "start": s.start, "goal": s.goal,
        "base_link": "wam_pedestal", "tip_link": "bh_grasp",
        "object": cage.ObjectModel.from_urdf(str(cage.scenes.root() / "objects/cabinet.urdf"),
                                             joints=["right_door_hinge"], handle_link="right_handle"),
    }
    return s, g, good


def callables(s, g):
    """(label, callable) for every public function and method."""
    out = []
    for name in cage.__all__:
        f = getattr(cage, name)
        if callable(f) and not inspect.isclass(f) and name not in SKIP and not name.startswith("_"):
            out.append((name, f))
    for obj, cls in [(s, cage.Scene), (s.robot, cage.RobotModel), (g, cage.GraspSet)]:
        for name, v in vars(cls).items():
            if name.startswith("_") or not callable(v):
                continue
            bound = getattr(obj, name)
            out.append((f"{cls.__name__}.{name}", bound))
    return out


def bad_values(param):
    if param in COUNTS:
        yield "negative", -5, "at least 1"
        yield "zero", 0, "at least 1"
    elif param in SEEDS:
        yield "negative", -1, "[0, 2^64)"
    elif param in ARRAYS:
        nd = ARRAYS[param]
        yield "text", "abc", "array of numbers"
        yield "wrong-dims", np.zeros((2,) * (nd + 1)) if nd < 3 else np.zeros(3), f"{nd}-D"
    elif param in POSE_OR_XYYAW:
        m = np.eye(4)
        m[0, 3] = math.nan
        yield "nan-pose", m, "base"
        yield "text", "abc", "base"


def test_every_count_seed_and_array_parameter_refuses_bad_values_naming_itself(world):
    s, g, good = world
    walked, unfilled = [], []
    for label, f in callables(s, g):
        try:
            sig = inspect.signature(f)
        except (TypeError, ValueError):
            pytest.fail(f"{label} has no signature to walk")
        params = [p for p in sig.parameters.values() if p.name != "self"]
        required = [p.name for p in params if p.default is inspect.Parameter.empty]
        if any(r not in good for r in required):
            unfilled.append((label, [r for r in required if r not in good]))
            continue
        kwargs = {r: good[r] for r in required}
        for p in params:
            if isinstance(p.default, bool):
                continue  # a flag that shares a name (Scene.render's seed=False)
            for case, value, words in bad_values(p.name):
                call = dict(kwargs, **{p.name: value})
                with pytest.raises(cage.CageError) as info:
                    f(**call)
                msg = str(info.value)
                assert p.name in msg, f"{label}({p.name}={value!r}): message does not name it: {msg}"
                assert words in msg, f"{label}({p.name}={value!r}): message does not say `{words}`: {msg}"
                walked.append((label, p.name, case))
    # A function the walk cannot call is one added since: give `good` a value for it.
    assert not unfilled, unfilled
    assert len(walked) >= 60, walked
    names = {w[1] for w in walked}
    assert {"trials", "seed", "q", "qs", "pose", "poses", "base", "intervals", "draws"} <= names, names


def test_array_parameters_take_lists_and_int_arrays(world):
    s, g, _ = world
    q = [0] * s.robot.dof
    np.testing.assert_allclose(s.robot.fk(q), s.robot.fk(np.zeros(s.robot.dof)))
    np.testing.assert_allclose(s.robot.fk_batch([q, q])[1], s.robot.fk(q))
    assert s.in_collision(tuple(s.home)) == s.in_collision(s.home)
    r = cage.task(s, q_start=list(s.home), grasps=g)
    assert r["status"] == "solved", r["reason"]
    t = cage.time_parameterize([[0, 0], [1, 1]], [1, 1], [1, 1])
    assert t["times"][-1] > 0


def test_obstacles_take_the_scene_files_own_forms(world):
    s, _, _ = world
    root = cage.scenes.root()
    wam = cage.RobotModel.from_urdf(str(root / "robots/wam/wam.urdf"), base_link="wam_pedestal", tip_link="bh_grasp")
    door = cage.ObjectModel.from_urdf(str(root / "objects/cabinet.urdf"), joints=["right_door_hinge"],
                                      handle_link="right_handle",
                                      pose=[[0, -1, 0, 0.97], [1, 0, 0, -0.52], [0, 0, 1, 0.75], [0, 0, 0, 1]])
    grip = cage.scenes.load("wam-easy").seed_grasp

    def scene(obstacles):
        return cage.Scene.from_models(wam, door, start=[0.0], goal=[1.57], seed_grasp=grip, obstacles=obstacles,
                                      base=[[1, 0, 0, 0.2], [0, 1, 0, 0.3], [0, 0, 1, 0], [0, 0, 0, 1]])

    as_file = scene([{"name": "post", "cylinder": {"radius": 0.05, "length": 1.0},
                      "pose": {"xyz": [2.0, 2.0, 0.5], "rpy": [0.0, 0.0, 0.3]}}])
    as_array = scene([{"name": "post", "cylinder": [0.05, 1.0],
                       "pose": [[math.cos(0.3), -math.sin(0.3), 0, 2.0], [math.sin(0.3), math.cos(0.3), 0, 2.0],
                                [0, 0, 1, 0.5], [0, 0, 0, 1]]}])
    # An empty list where a list of rows goes is no rows (no waypoints), not a shape error.
    assert len(cage.Scene.from_models(wam, door, start=[0.0], goal=[1.57], seed_grasp=grip, via=[],
                                      base=np.eye(4)).waypoints) == 2
    a = [sh for sh in as_file.shapes(as_file.home) if sh["owner"] == "post"]
    b = [sh for sh in as_array.shapes(as_array.home) if sh["owner"] == "post"]
    assert len(a) == 1 and len(b) == 1, (a, b)
    np.testing.assert_allclose(a[0]["pose"], b[0]["pose"], atol=1e-12)
    quat = scene([{"name": "post", "cylinder": {"radius": 0.05, "length": 1.0},
                   "pose": {"xyz": [2.0, 2.0, 0.5], "quat_wxyz": [math.cos(0.15), 0, 0, math.sin(0.15)]}}])
    c = [sh for sh in quat.shapes(quat.home) if sh["owner"] == "post"]
    np.testing.assert_allclose(c[0]["pose"], a[0]["pose"], atol=1e-12)
    for bad, words in [
        ({"name": "post", "cylindre": [0.05, 1.0]}, ["obstacles[0]", "cylindre", "cylinder"]),
        ({"box": [1, 1, 1]}, ["obstacles[0]", "name"]),
        ({"name": "x", "box": [1, 1, 1], "pose": [1, 2]}, ["obstacles[0].pose", "2-D"]),
        ({"name": "x", "box": [1, 1, 1], "pose": {"xyz": [0, 0, 0], "rpy": [0, 0, 0], "quat_wxyz": [1, 0, 0, 0]}},
         ["obstacles[0]"]),
        ({"name": "x", "mesh": "/nonexistent/shelf.stl"}, ["/nonexistent/shelf.stl"]),
    ]:
        with pytest.raises(cage.CageError) as info:
            scene([bad])
        for w in words:
            assert w in str(info.value), (bad, str(info.value))
