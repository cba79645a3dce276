"""cage.record: a rerun recording that loads back with one pose per shape per step."""
from collections import Counter
import subprocess
import os

import numpy as np
import pytest

import cage
from conftest import scene_path

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402


@pytest.fixture(scope="module")
def manus():
    s = cage.Scene.load(scene_path("manus-door"))
    g = cage.GraspSet.load(s, scene_path("manus-door").with_suffix(".grasps.json"))
    return s, g


def rows(path):
    """Transform rows (time-indexed) and static chunks per entity in an .rrd file."""
    moving, static = Counter(), Counter()
    for ch in RrdReader(path).stream():
        (static if ch.is_static else moving)[ch.entity_path.lstrip("/")] += ch.num_rows
    return moving, static


def test_a_plan_records_every_shape_at_every_step(manus, tmp_path):
    s, g = manus
    p = cage.plan(s, g)
    out = cage.record(s, p, tmp_path / "plan.rrd", grasps=g)
    assert out["frames"] == len(p) and out["shapes"] == len(s.shapes(s.home))
    moving, static = rows(tmp_path / "plan.rrd")
    shapes = s.shapes(s.home)
    for i, sh in enumerate(shapes):
        entity = f"world/{sh['group']}/{sh['owner']}/{i}"
        assert moving[entity] == len(p), entity
        assert static[entity] >= 1, entity  # its mesh
    # Every robot link with geometry has a pose per step.
    links = {sh["owner"] for sh in shapes if sh["group"] == "robot"}
    assert links <= set(s.robot.link_names) and len(links) >= 6
    assert static["world/grasps"] >= 1
    # The poses recorded are the scene's own: the last step's first robot shape.
    last = s.shapes(p.q[-1], p.rho[-1], p.base)
    poses = s.shape_poses(p.q, p.rho, p.base)
    assert np.allclose(poses[-1, 0], last[0]["pose"])
    # Nothing the user has is overwritten silently.
    with pytest.raises(cage.CageIOError, match="exists"):
        cage.record(s, p, tmp_path / "plan.rrd")
    cage.record(s, p, tmp_path / "plan.rrd", overwrite=True)


def test_the_cli_records_a_trajectory_file(manus, tmp_path):
    s, _ = manus
    cli = os.environ.get("CAGE_BIN", "target/release/cage")
    traj = tmp_path / "traj.json"
    subprocess.run([cli, "task", str(scene_path("manus-door")), "-q", "-o", str(traj)], check=True,
                   stdout=subprocess.DEVNULL)
    env = {**os.environ, "CAGE_PYTHON": os.environ.get("CAGE_PYTHON", __import__("sys").executable)}
    r = subprocess.run([cli, "record", str(scene_path("manus-door")), str(traj), "-o", str(tmp_path / "t.rrd")],
                       env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = cage.motion(s, str(traj))
    assert m["kind"] == "trajectory"
    moving, _ = rows(tmp_path / "t.rrd")
    assert set(moving.values()) >= {len(m["t"])}
    # Again without --force: refused, exit 2, the recording kept.
    size = (tmp_path / "t.rrd").stat().st_size
    r = subprocess.run([cli, "record", str(scene_path("manus-door")), str(traj), "-o", str(tmp_path / "t.rrd")],
                       env=env, capture_output=True, text=True)
    assert r.returncode == 2 and "--force" in r.stderr
    assert (tmp_path / "t.rrd").stat().st_size == size
    # A Python without cage: a clear error naming the fix.
    r = subprocess.run([cli, "view", str(scene_path("manus-door"))], env={**env, "CAGE_PYTHON": "/nonexistent/python"},
                       capture_output=True, text=True)
    assert r.returncode == 2 and "CAGE_PYTHON" in r.stderr


def test_a_task_file_is_refused_with_what_to_pass_instead(manus, tmp_path):
    s, _ = manus
    t = tmp_path / "task.json"
    t.write_text('{"format": "cage-task"}')
    with pytest.raises(cage.InvalidValueError, match="trajectory"):
        cage.motion(s, str(t))
    with pytest.raises(cage.InvalidValueError, match="without `trajectory` or `segments`"):
        cage.motion(s, {"q": 1})


def test_a_whole_task_plays_timed_or_by_its_waypoints(manus, tmp_path):
    s, g = manus
    task = cage.task(s, grasps=g, end="home")
    assert task["status"] == "solved"
    m = cage.motion(s, task)
    assert m["kind"] == "task"
    assert len(m["t"]) == sum(len(seg["q"]) for seg in task["segments"])
    assert np.allclose(m["base"], task["base"])
    timed = cage.task(s, grasps=g, end="home", period=0.02)
    mt = cage.motion(s, timed)
    assert np.array_equal(mt["t"], timed["trajectory"]["t"]) and mt["t"][-1] > 0
    out = cage.record(s, timed, tmp_path / "task.rrd")
    assert out["frames"] == len(mt["t"]) and abs(out["duration"] - mt["t"][-1]) < 1e-12


def test_a_carried_item_moves_with_the_hand_in_playback(tmp_path):
    s = cage.Scene.load(scene_path("wam-cabinet-cup"))
    assert s.items
    task = cage.task(s, period=0.02)
    assert task["status"] == "solved", task["reason"]
    m = cage.motion(s, task)
    held = np.asarray(m["held"])
    poses = np.asarray(m["item_poses"])
    assert poses.shape == (len(m["t"]), len(s.items), 4, 4)
    assert (held >= 0).any() and held[0] == -1
    # While held, the item keeps its pose in the tip frame; before, it rests where it was.
    tips = np.array([s.robot.tip_pose(q, m["base"]) for q in m["q"]])
    rel = np.einsum("nij,njk->nik", np.linalg.inv(tips[held == 0]), poses[held == 0, 0])
    assert np.allclose(rel, rel[0], atol=1e-9)
    first = int(np.argmax(held == 0))
    assert np.allclose(poses[:first, 0], poses[0, 0])
    assert not np.allclose(poses[-1, 0], poses[0, 0], atol=1e-3)  # carried somewhere else
    # The recording and the viewer's meshes include the item's shapes.
    out = cage.record(s, task, tmp_path / "cup.rrd")
    assert out["shapes"] == len(s.shapes(s.home)) + len(s.item_shapes())
    moving, _ = rows(tmp_path / "cup.rrd")
    item_entities = [e for e in moving if e.startswith("world/item/")]
    assert item_entities and all(moving[e] == len(m["t"]) for e in item_entities)
