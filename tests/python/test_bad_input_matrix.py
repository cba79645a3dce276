"""The bad-input matrix: for each input surface (CLI flags, Python arguments, files), the
classes missing, wrong type, NaN/inf, out of range, empty, huge, unknown name, wrong
length. Each must fail with a clear message naming what was wrong: exit 2 from the CLI,
a cage.CageError subclass from Python. It must never panic, and it must never leave a
partial output file."""
import math
import os
import subprocess

import numpy as np
import pytest

import cage
from conftest import scene_path

CLI = os.environ.get("CAGE_BIN", "target/release/cage")
MANUS = str(scene_path("manus-door"))

# (command line after `cage`, a word the message must contain)
CLI_CASES = [
    # missing
    (["plan"], "SCENE"),
    (["plan", "/nonexistent/scene.toml"], "/nonexistent/scene.toml"),
    (["simulate", MANUS, "/nonexistent/plan.json"], "/nonexistent/plan.json"),
    # wrong type
    (["plan", MANUS, "--seed", "abc"], "--seed"),
    (["plan", MANUS, "--time-limit", "soon"], "--time-limit"),
    (["plan", MANUS, "--max-expansions", "-5"], "-5"),
    (["fk", MANUS, "--q", "a", "b"], "--q"),
    # NaN / inf
    (["plan", MANUS, "--base", "nan", "0", "0"], "nan"),
    (["plan", MANUS, "--base", "0", "inf", "0"], "inf"),
    (["fk", MANUS, "--q", "nan", "0", "0", "0", "0", "0"], "NaN"),
    # out of range
    (["plan", MANUS, "--max-expansions", "0"], "max_expansions"),
    (["experiment", MANUS, "--trials", "0"], "trials"),
    (["experiment", MANUS, "--trials", "-5"], "must be at least 1"),
    (["place", MANUS, "--grid", "3", "-1", "2"], "must be at least 1"),
    (["experiment", MANUS, "--trials", "100000000"], "at most"),
    (["experiment", MANUS, "--grid", "100000", "100000", "100"], "at most"),
    (["experiment", MANUS, "--time-limit", "1000000s"], "time_limit"),
    (["plan", MANUS, "--seed", "99999999999999999999999"], "--seed"),
    (["seed", MANUS, "--top", "0"], "seed top"),
    (["seed", MANUS, "--top", "x"], "--top"),
    # wrong length
    (["fk", MANUS, "--q", "0", "0"], "6"),
    (["plan", MANUS, "--base", "0", "0"], "--base"),
    # unknown name
    (["plan", MANUS, "--planner", "rrt"], "rrt"),
    (["experiment", MANUS, "--planners", "discrete,rrt"], "rrt"),
    (["render", MANUS, "--view", "diagonal", "-o", "OUT.svg"], "diagonal"),
]


def run_cli(args, tmp_path):
    args = [a.replace("OUT", str(tmp_path / "out")) for a in args]
    return subprocess.run([CLI, *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("args,word", CLI_CASES, ids=[" ".join(a[:4]) for a, _ in CLI_CASES])
def test_the_cli_refuses_bad_input_with_exit_2(args, word, tmp_path):
    before = set(os.listdir(tmp_path))
    r = run_cli(args, tmp_path)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "panicked" not in r.stderr and "RUST_BACKTRACE" not in r.stderr, r.stderr
    assert word.lower() in r.stderr.lower(), r.stderr
    assert set(os.listdir(tmp_path)) == before, "a failed command left a file"


def test_bad_files_from_the_cli(tmp_path):
    cases = {
        "empty.toml": "",
        "binary.toml": "\x00\x01\x02\xff",
        "duplicate.toml": open(MANUS).read() + "\n[robot]\nurdf = 'x.urdf'\n",
        "huge-number.toml": open(MANUS).read().replace("step = 0.04", "step = 1e308"),
    }
    # The scenes name ../robots and ../objects: lay them out as the bundled ones are.
    (tmp_path / "scenes").mkdir()
    for d in ("robots", "objects"):
        (tmp_path / d).symlink_to(scene_path("manus-door").parents[1] / d)
    for name, text in cases.items():
        p = tmp_path / "scenes" / name
        p.write_text(text, errors="surrogateescape") if "\x00" not in text else p.write_bytes(text.encode("latin-1"))
        r = subprocess.run([CLI, "check", str(p)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, (name, r.stdout, r.stderr)
        assert name in r.stderr and "panicked" not in r.stderr, (name, r.stderr)
    # A plan file that is not one, for another scene, and cut short.
    good = tmp_path / "plan.json"
    subprocess.run([CLI, "plan", MANUS, "-q", "-o", str(good)], check=True, capture_output=True)
    text = good.read_text()
    for name, bad in {"cut.json": text[: len(text) // 2], "notjson.json": "plan", "empty.json": ""}.items():
        p = tmp_path / name
        p.write_text(bad)
        r = subprocess.run([CLI, "simulate", MANUS, str(p)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and name in r.stderr and "panicked" not in r.stderr, (name, r.stderr)
    r = subprocess.run([CLI, "simulate", str(scene_path("panda-drawer")), str(good)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and "panicked" not in r.stderr, r.stderr


@pytest.fixture(scope="module")
def manus():
    s = cage.Scene.load(MANUS)
    return s, cage.GraspSet.load(s, scene_path("manus-door").with_suffix(".grasps.json"))


PY_CASES = [
    # (call, exception class, word)
    ("plan-planner", lambda s, g: cage.plan(s, g, planner="rrt"), cage.InvalidValueError, "rrt"),
    ("plan-nan-time", lambda s, g: cage.plan(s, g, time_limit=math.nan), cage.CageError, "time_limit"),
    ("plan-inf-time", lambda s, g: cage.plan(s, g, time_limit=math.inf), cage.CageError, "time_limit"),
    ("plan-base-length", lambda s, g: cage.plan(s, g, base=[0.0, 1.0]), cage.CageError, "base"),
    ("plan-base-nan", lambda s, g: cage.plan(s, g, base=[0.0, math.nan, 0.0]), cage.CageError, "base"),
    ("plan-expansions-0", lambda s, g: cage.plan(s, g, max_expansions=0), cage.CageError, "max_expansions"),
    ("plan-options-unknown", lambda s, g: cage.plan(s, g, options={"warp": 9}), cage.CageError, "warp"),
    ("fk-length", lambda s, g: s.robot.fk(np.zeros(3)), cage.CageError, "6"),
    ("fk-nan", lambda s, g: s.robot.fk(np.full(6, np.nan)), cage.CageError, "NaN"),
    ("collision-rho-range", lambda s, g: s.in_collision(s.home, rho=np.array([9.0])), cage.CageError, "rho"),
    ("batch-width", lambda s, g: s.in_collision_batch(np.zeros((4, 2))), cage.CageError, "dof"),
    ("shape-poses-rows", lambda s, g: s.shape_poses(np.zeros((3, 6)), np.zeros((2, 1))), cage.CageError, "rhos"),
    ("experiment-trials-0", lambda s, g: cage.experiment(s, g, trials=0), cage.InvalidValueError, "trials"),
    ("seed-top-0", lambda s, g: cage.seed(s, top=0), cage.InvalidValueError, "top"),
    ("experiment-huge", lambda s, g: cage.experiment(s, g, trials=10**8), cage.InvalidValueError, "at most"),
    ("experiment-planners", lambda s, g: cage.experiment(s, g, planners=[]), cage.InvalidValueError, "planner"),
    ("experiment-executor", lambda s, g: cage.experiment(s, g, executor=42), cage.InvalidValueError, "executor"),
    ("motion-type", lambda s, g: cage.motion(s, 3.5), cage.InvalidValueError, "cage.Plan"),
    ("grasps-json", lambda s, g: cage.GraspSet.from_json(s, "{}"), cage.GraspFileError, "grasp"),
    ("grasps-empty", lambda s, g: cage.GraspSet.from_json(s, ""), cage.GraspFileError, "grasp"),
    ("scene-missing", lambda s, g: cage.Scene.load("/nonexistent.toml"), cage.CageIOError, "/nonexistent.toml"),
    ("scene-bundled", lambda s, g: cage.scenes.path("no-such-scene"), cage.UnknownNameError, "wam-easy"),
    ("view-group", lambda s, g: cage.Viewer.set_visible(None, "sky", True), cage.InvalidValueError, "sky"),
    ("record-exists", lambda s, g: cage.record(s, cage.plan(s, g), MANUS), cage.CageIOError, "exists"),
]


@pytest.mark.parametrize("name,call,exc,word", PY_CASES, ids=[c[0] for c in PY_CASES])
def test_python_refuses_bad_input_with_a_cage_error(manus, name, call, exc, word):
    s, g = manus
    with pytest.raises(exc) as info:
        call(s, g)
    assert word.lower() in str(info.value).lower(), str(info.value)
