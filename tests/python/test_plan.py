"""cage.plan from Python: results as numpy arrays, validation, files, errors, Ctrl-C."""
import signal
import threading

import numpy as np
import pytest

import cage
from conftest import SCENES, scene_path


@pytest.fixture(scope="module")
def manus():
    s = cage.Scene.load(scene_path("manus-door"))
    return s, cage.GraspSet.load(s, scene_path("manus-door").with_suffix(".grasps.json"))


@pytest.mark.parametrize("planner", ["discrete", "randomized"])
def test_relaxed_planners_solve_and_validate(manus, planner):
    s, g = manus
    r = cage.plan(s, g, planner=planner, seed=3)
    assert r.status == "solved" and r.solved and r.reason == ""
    assert r.valid is True and r.failures == []
    n = len(r)
    assert r.q.shape == (n, 6) and r.q.dtype == np.float64
    assert r.rho.shape == (n, 1)
    assert r.rho[0, 0] == s.start[0] and r.rho[-1, 0] == s.goal[0]
    assert r.grasp_index.shape == (n,)
    assert int(r.grasp_index[-1]) in set(g.contact.tolist())
    assert r.joint_names == s.robot.joint_names
    assert set(r.stats) == {"expansions", "ik_calls", "collision_checks", "seconds"}
    # Every step's hand is where its grasp puts it (checked here without the validator).
    for q, rho, k in zip(r.q, r.rho, r.grasp_index):
        hand = s.robot.tip_pose(q, base=s.base_pose)
        want = s.task_frame(rho) @ g.poses[k]
        assert np.allclose(hand, want, atol=1e-6)
    assert r.validate() == []


def test_the_rigid_baseline_fails_where_caging_succeeds(manus):
    s, g = manus
    r = cage.plan(s, g, planner="fixed")
    assert r.status == "no_solution"
    assert "held rigidly" in r.reason
    assert r.q.shape == (0, 6) and r.valid is None


def test_same_seed_same_plan(manus):
    s, g = manus
    a = cage.plan(s, g, planner="randomized", seed=7)
    b = cage.plan(s, g, planner="randomized", seed=7)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.grasp_index, b.grasp_index)


def test_base_as_xyyaw_or_matrix(manus):
    s, g = manus
    t = s.base_pose
    yaw = np.arctan2(t[1, 0], t[0, 0])
    a = cage.plan(s, g, base=(t[0, 3], t[1, 3], yaw))
    b = cage.plan(s, g, base=t)
    assert a.solved and b.solved
    assert np.allclose(a.base, b.base)
    far = cage.plan(s, g, base=(5.0, 5.0, 0.0))
    assert far.status == "no_solution" and "rho" in far.reason


def test_save_and_load(manus, tmp_path):
    s, g = manus
    r = cage.plan(s, g)
    f = tmp_path / "plan.json"
    r.save(f)
    with pytest.raises(cage.InvalidValueError, match="exists"):
        r.save(f)
    back = cage.Plan.load(s, f)
    assert np.array_equal(back.q, r.q) and back.status == "solved"
    assert back.validate(g) == []
    with pytest.raises(cage.InvalidValueError, match="grasp set"):
        back.validate()
    r.save(tmp_path / "plan.csv")
    head = (tmp_path / "plan.csv").read_text().splitlines()[0]
    assert head.split(",")[:2] == ["step", "door_hinge"]
    with pytest.raises(cage.InvalidValueError, match="json or .csv"):
        r.save(tmp_path / "plan.txt")


def test_bad_arguments_raise(manus):
    s, g = manus
    with pytest.raises(cage.InvalidValueError, match="not a planner"):
        cage.plan(s, g, planner="rrt")
    with pytest.raises(ValueError, match="time_limit"):
        cage.plan(s, g, time_limit=-1.0)
    with pytest.raises(cage.InvalidValueError, match="base"):
        cage.plan(s, g, base=(1.0, 2.0))
    with pytest.raises(cage.InvalidValueError, match="epsilon2"):
        cage.plan(s, g, options={"epsilon2": -1.0})
    with pytest.raises(cage.InvalidValueError, match="unknown field"):
        cage.plan(s, g, options={"epsilon_2": 0.3})


def test_options_and_budget(manus):
    s, g = manus
    r = cage.plan(s, g, max_expansions=2)
    assert r.status == "timeout" and "expansion limit of 2" in r.reason
    r = cage.plan(s, g, options={"discrete": {"max_children": 4}, "null_step": 0.0})
    assert r.solved and r.valid


def test_a_stalled_randomized_tree_restarts_and_says_so():
    # WAM-easy at a placement where the randomized search stalls: with a patience of 50
    # expansions, 400 expansions grow three trees, and the reason counts the restarts; with
    # restarts off, one tree and no such words. A negative patience is refused.
    s = cage.Scene.load(scene_path("wam-easy"))
    g = cage.GraspSet.load(s, scene_path("wam-easy").with_suffix(".grasps.json"))
    kw = dict(planner="randomized", base=(-0.09418614126418112, 0.05106630720839603,
                                         0.3955515754152834), max_expansions=400, time_limit=0.0)
    r = cage.plan(s, g, options={"randomized": {"stall_expansions": 50}}, **kw)
    assert r.status == "timeout" and "trees restarted after stalling" in r.reason, r.reason
    r = cage.plan(s, g, options={"randomized": {"stall_expansions": 0}}, **kw)
    assert r.status == "timeout" and "restarted" not in r.reason, r.reason
    # With `stall_trees = 1` the search stops by itself once a new tree gets no further.
    r = cage.plan(s, g, options={"randomized": {"stall_expansions": 50, "stall_trees": 1}},
                  **dict(kw, max_expansions=2000))
    assert r.status == "timeout" and r.reason.startswith("the search stalled"), r.reason
    assert r.stats["expansions"] < 2000
    with pytest.raises(cage.InvalidValueError, match="options"):
        cage.plan(s, g, options={"randomized": {"stall_expansions": -1}}, **kw)
    # With a patience of 100 the search stops by itself, the same way each time (the rule
    # counts expansions); with patience 0 it goes on well past that (here to a plan).
    kw = dict(kw, max_expansions=20000)
    r = cage.plan(s, g, options={"randomized": {"patience": 100}}, **kw)
    assert r.status == "timeout" and r.reason.startswith("stalled: no progress"), r.reason
    assert "(patience 100)" in r.reason and r.stats["expansions"] < 20000, r.reason
    again = cage.plan(s, g, options={"randomized": {"patience": 100}}, **kw)
    assert again.stats["expansions"] == r.stats["expansions"] and again.reason == r.reason
    patient = r.stats["expansions"]
    r = cage.plan(s, g, options={"randomized": {"patience": 0}}, **dict(kw, max_expansions=3000))
    assert r.stats["expansions"] > 2 * patient, (r.status, r.reason, r.stats["expansions"])


def test_the_discrete_search_forward_from_the_start_is_an_option():
    # WAM-easy at a placement where the backward search needs thousands of expansions for
    # its last step: with the forward turns (the default) a valid plan inside 2,000, without
    # them the expansion limit.
    s = cage.Scene.load(scene_path("wam-easy"))
    g = cage.GraspSet.load(s, scene_path("wam-easy").with_suffix(".grasps.json"))
    kw = dict(planner="discrete", base=(-0.0942, 0.0511, 0.3956), max_expansions=2000,
              time_limit=0.0)
    r = cage.plan(s, g, **kw)
    assert r.solved and r.valid and r.stats["expansions"] < 2000, r.reason
    r = cage.plan(s, g, options={"discrete": {"forward": False}}, **kw)
    assert r.status == "timeout" and "expansion limit of 2000" in r.reason, r.reason
    with pytest.raises(cage.InvalidValueError, match="options"):
        cage.plan(s, g, options={"discrete": {"forward": 1.5}}, **kw)


def test_ctrl_c_cancels_a_long_plan(sigint):
    # A discrete search that runs long (WAM-easy at a placement where the backward search
    # needs thousands of expansions for its last step, with the forward turns off: 0.68 s
    # and 11,059 expansions on the development machine): a SIGINT 0.15 s in must come out
    # of cage.plan as KeyboardInterrupt (a plan that returned would reach the fail).
    s = cage.Scene.load(scene_path("wam-easy"))
    g = cage.GraspSet.load(s, scene_path("wam-easy").with_suffix(".grasps.json"))
    timer = threading.Timer(0.15, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            r = cage.plan(
                s, g, planner="discrete", time_limit=120.0, base=(-0.0942, 0.0511, 0.3956),
                options={"discrete": {"forward": False}},
            )
            pytest.fail(f"no interrupt: {r!r}")
    finally:
        timer.cancel()


def test_experiment_and_place(manus):
    s, g = manus
    records, summary = cage.experiment(s, g, grid=(3, 3, 2), time_limit=0.0,
                                       max_expansions=400, seed=1)
    rows = records.to_dict("records") if hasattr(records, "to_dict") else records
    assert len(rows) == 18 * 3
    assert {r["planner"] for r in rows} == {"discrete", "randomized", "fixed"}
    assert set(rows[0]) >= {"trial", "x", "y", "yaw", "status", "reason", "seconds",
                            "path_length", "grasp_switches", "ik_calls", "collision_checks"}
    d = next(p for p in summary["planners"] if p["planner"] == "discrete")
    assert d["successes"] == sum(r["status"] == "solved" for r in rows if r["planner"] == "discrete")
    assert "Table II" in summary["markdown"]
    again, _ = cage.experiment(s, g, grid=(3, 3, 2), time_limit=0.0, max_expansions=400, seed=1)
    rows2 = again.to_dict("records") if hasattr(again, "to_dict") else again
    strip = lambda rs: [{k: v for k, v in r.items() if k != "seconds"} for r in rs]
    assert strip(rows) == strip(rows2)
    # Ranking an experiment's records is the same as ranking them from the CLI's --from.
    ranked = cage.place(s, g, records=records, top=100)
    assert {(b["x"], b["y"], b["yaw"]) for b in ranked} <= {(r["x"], r["y"], r["yaw"]) for r in rows}
    assert len(ranked) == len({r["trial"] for r in rows if r["status"] == "solved"})
    best = cage.place(s, g, grid=(4, 4, 2), top=3)
    assert 1 <= len(best) <= 3
    c = [b["clearance"] if b["clearance"] is not None else float("inf") for b in best]
    assert c == sorted(c, reverse=True)
    # Where place says to stand, planning works (with some planner and seed: the trial there
    # used its own seed).
    base = (best[0]["x"], best[0]["y"], best[0]["yaw"])
    tries = [cage.plan(s, g, base=base, planner=p, seed=k)
             for p in ("discrete", "randomized") for k in range(4)]
    assert any(r.solved and r.valid for r in tries)
    with pytest.raises(cage.InvalidValueError, match="at least 1"):
        cage.experiment(s, g, trials=0)


def test_experiment_folder_resumes_as_the_cli_does(manus, tmp_path):
    s, g = manus
    out = tmp_path / "exp"
    kw = dict(grid=(2, 2, 1), time_limit=0.0, max_expansions=300, seed=2)
    first, _ = cage.experiment(s, g, out=out, **kw)
    rows = first.to_dict("records") if hasattr(first, "to_dict") else first
    lines = (out / "records.jsonl").read_text().splitlines()
    assert len(lines) == len(rows) == 4 * 3
    assert (out / "summary.md").read_text().startswith("# Experiment")
    assert (out / "feasibility.png").stat().st_size > 0
    # The same experiment again: refused without resume or force.
    with pytest.raises(cage.CageError, match="already holds this experiment"):
        cage.experiment(s, g, out=out, **kw)
    # An interrupted run: drop the last trial (and cut a line), then resume.
    keep = [l for l in lines if '"trial":3' not in l.replace(" ", "")]
    (out / "records.jsonl").write_text("\n".join(keep) + "\n" + keep[0][:20])
    again, _ = cage.experiment(s, g, out=out, resume=True, **kw)
    rows2 = again.to_dict("records") if hasattr(again, "to_dict") else again
    strip = lambda rs: sorted((r["trial"], r["planner"], r["status"]) for r in rs)
    assert strip(rows2) == strip(rows)
    assert len((out / "records.jsonl").read_text().splitlines()) == 12
    # Another experiment in the same folder: refused unless forced.
    with pytest.raises(cage.CageError, match="different experiment"):
        cage.experiment(s, g, out=out, **{**kw, "seed": 3})
    cage.experiment(s, g, out=out, force=True, **{**kw, "seed": 3})
    with pytest.raises(cage.InvalidValueError, match="not a planner"):
        cage.experiment(s, g, planners=["rrt"])


def test_experiment_without_records_in_memory_tallies_the_same_summary(manus, tmp_path):
    s, g = manus
    kw = dict(grid=(3, 2, 1), time_limit=0.0, max_expansions=300, seed=4)
    rows, full = cage.experiment(s, g, **kw)
    rows = rows.to_dict("records") if hasattr(rows, "to_dict") else rows
    # No records held: neither returned nor kept, in memory or streamed to a folder.
    for out in (None, tmp_path / "lean"):
        none, lean = cage.experiment(s, g, out=out, return_records=False, **kw)
        assert none is None
        assert lean["trials"] == full["trials"] == 6
        for a, b in zip(lean["planners"], full["planners"]):
            assert (a["planner"], a["trials"], a["successes"]) == (
                b["planner"], b["trials"], b["successes"])
        assert [p["successes"] for p in lean["planners"]] == [
            sum(r["status"] == "solved" for r in rows if r["planner"] == k)
            for k in ("discrete", "randomized", "fixed")
        ]
    lines = (tmp_path / "lean" / "records.jsonl").read_text().splitlines()
    assert len(lines) == 18
    assert (tmp_path / "lean" / "summary.md").read_text().startswith("# Experiment")


def test_whole_task_from_the_robots_configuration(manus):
    s, g = manus
    t = cage.task(s, s.home, g, end=None, planner="randomized")
    assert t["status"] == "solved" and t["valid"], t["reason"]
    kinds = [seg["kind"] for seg in t["segments"]]
    # The open hand approaches and closes onto the grasp (a hand closed part of the way at
    # the pre-grasp pose where the open one does not fit).
    assert [k for k in kinds if k not in ("open_hand", "close_hand")] == ["free", "approach", "caging"]
    assert kinds[kinds.index("caging") - 1] == "close_hand", kinds
    first = t["segments"][0]["q"]
    np.testing.assert_array_equal(first[0], s.home)
    caging = t["segments"][kinds.index("caging")]
    assert caging["q"].shape[1] == 6 and (caging["grasp"] >= 0).all()
    assert (caging["hand"] == 0).all()
    approach = t["segments"][kinds.index("approach")]
    assert (approach["grasp"] == -1).all() and (approach["hand"] > 0).all()
    assert s.hand["joints"] == ["manus_finger_left_joint"] and s.hand["open_from"] == ["lower"]
    (sm,) = t["smoothing"]
    assert sm["switches_after"] <= sm["switches_before"]
    assert t["stages"] == ["open"]
    # Joined: each segment starts where the one before ended.
    for a, b in zip(t["segments"], t["segments"][1:]):
        np.testing.assert_array_equal(a["q"][-1], b["q"][0])
    # The free motion keeps the scene's clearance (1 cm, or what a near end keeps); the
    # other segments are checked exactly; the least distance met is at least what is kept.
    assert len(t["clearances"]) == len(t["segments"])
    for seg, c in zip(t["segments"], t["clearances"]):
        if seg["kind"] == "free":
            assert c["promised"]["full"] == 0.01 and 0 <= c["promised"]["ends"] <= 0.01
            assert c["least"] is None or c["least"]["distance"] >= c["promised"]["ends"] - 1e-9
        else:
            assert c["promised"] == {"full": 0.0, "ends": 0.0}
    # Timed: every sample within the limits, from rest at the start.
    timed = cage.task(s, s.home, g, planner="discrete", period=0.004)["trajectory"]
    assert timed["valid"], timed["failures"]
    assert np.all(np.abs(timed["qd"]) <= timed["velocity_limits"] * (1 + 1e-6))
    assert np.all(np.abs(timed["qdd"]) <= timed["acceleration_limit"] * (1 + 1e-6))
    np.testing.assert_allclose(timed["q"][0], s.home, atol=1e-9)
    assert np.all(np.diff(timed["t"]) <= 0.004 + 1e-12) and np.all(np.diff(timed["t"]) > 0)
    # The hand's channels: one value per hand joint per sample, and the gripper commands.
    assert timed["hand_q"].shape == (len(timed["t"]), 1)
    assert timed["hand_joint_names"] == s.hand["joints"]
    shapes = [c["shape"] for c in timed["gripper"]]
    assert shapes[0] == "open" and "preshape" in shapes, shapes
    # Any sequence where an array is taken (np.asarray semantics): a list of floats or ints.
    listed = cage.task(s, [float(v) for v in s.home], g, planner="discrete")
    assert listed["status"] == "solved", listed["reason"]
    np.testing.assert_array_equal(s.robot.fk([0] * 6), s.robot.fk(np.zeros(6)))
    with pytest.raises(cage.InvalidValueError, match="start configuration"):
        cage.task(s, np.zeros(3), g)
    with pytest.raises(cage.InvalidValueError, match="home"):
        cage.task(s, s.home, g, end="there")


def test_fig8_stages_from_the_scene_and_from_dicts():
    s = cage.Scene.load(scene_path("wam-cabinet-cup"))
    g = cage.GraspSet.load(s, SCENES / "wam-cabinet-cup.grasps.json")
    assert s.items == ["mug"]
    assert [next(k for k in st if k != "name") for st in s.stages] == [
        "open", "carry", "release", "close", "move"]
    t = cage.task(s, grasps=g, period=0.004)
    assert t["status"] == "solved" and t["valid"], (t["reason"], t["failures"])
    assert t["stages"] == [st["name"] for st in s.stages]
    kinds = [seg["kind"] for seg in t["segments"]]
    for k in ["pick", "lift", "place", "release"]:
        assert kinds.count(k) == 1, kinds
    held = [seg["item"] for seg in t["segments"] if seg["kind"] in ("lift", "place")]
    assert held == [0, 0]
    timed = t["trajectory"]
    assert timed["valid"], timed["failures"]
    assert np.all(np.diff(timed["stage"]) >= 0) and timed["stage"][-1] == len(s.stages) - 1
    np.testing.assert_allclose(timed["q"][-1], s.home, atol=1e-9)
    # The same stages as dicts (scene keys): open and close only.
    t = cage.task(s, grasps=g, stages=[{"kind": "open", "to": [1.2]}, {"kind": "close"}])
    assert t["status"] == "solved" and t["valid"], t["reason"]
    assert t["stages"] == ["open", "close"]
    # Bad stages name the stage and the field.
    with pytest.raises(cage.InvalidValueError, match="leaves the object"):
        cage.task(s, grasps=g, stages=[{"kind": "close"}])
    with pytest.raises(cage.UnknownNameError, match="stage kind"):
        cage.task(s, grasps=g, stages=[{"kind": "fly"}])
    with pytest.raises(cage.CageError, match="needs `item`"):
        cage.task(s, grasps=g, stages=[{"kind": "carry", "to": {"xyz": [0.8, -0.4, 1.0]}}])
    with pytest.raises(cage.InvalidValueError, match="stage dicts"):
        cage.task(s, grasps=g, stages=[{"kind": "open", "speed": 3}])


def test_the_task_writes_ros2_goals_for_arm_and_hand(manus, tmp_path):
    import yaml

    s, g = manus
    out = tmp_path / "traj.yaml"
    t = cage.task(s, s.home, g, planner="discrete", ros2=out)
    timed = t["trajectory"]
    assert timed["valid"], timed["failures"]
    assert [str(f) for f in timed["ros2_files"]] == [str(out), str(tmp_path / "traj.hand.yaml")]
    arm = yaml.safe_load(out.read_text())["trajectory"]
    assert arm["joint_names"] == s.robot.joint_names
    ns = [p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in arm["points"]]
    assert all(b > a for a, b in zip(ns, ns[1:]))
    assert all(len(p["positions"]) == len(p["velocities"]) == len(p["accelerations"]) == 6 for p in arm["points"])
    hand = yaml.safe_load((tmp_path / "traj.hand.yaml").read_text())["trajectory"]
    assert hand["joint_names"] == s.hand["joints"]
    with pytest.raises(ValueError, match="yaml"):
        cage.task(s, s.home, g, ros2=tmp_path / "traj.json")


def test_files_made_for_another_scene_are_refused_by_every_reader(manus, tmp_path):
    """Plan.load, cage.simulate, cage.motion (what view and record read) and the CLI refuse
    a plan or trajectory file made for another scene, in one sentence naming both, before
    anything runs; force=True / --force takes it anyway. A plan object planned for another
    scene is refused by simulate too."""
    import subprocess

    from conftest import CAGE_BIN

    s, g = manus
    other = cage.scenes.load("panda-drawer")
    p = cage.plan(s, g, planner="discrete")
    path = tmp_path / "plan.json"
    p.save(path)
    text = path.read_text()
    assert '"scene": "manus-door"' in text and '"fingerprint": "' in text
    want = "plan.json was made for `manus-door`; this is `panda-drawer`"
    for call in (lambda: cage.Plan.load(other, path), lambda: cage.simulate(other, plan=str(path)),
                 lambda: cage.motion(other, str(path)), lambda: cage.simulate(other, plan=p)):
        with pytest.raises(cage.PlanFileError, match="was made for `manus-door`") as info:
            call()
        assert "force" in str(info.value)
    with pytest.raises(cage.PlanFileError) as info:
        cage.Plan.load(other, path)
    assert want in str(info.value)
    assert len(cage.Plan.load(other, path, force=True)) == len(p)
    # Forced past the scene check, what the file holds is still checked against the scene.
    with pytest.raises(cage.InvalidValueError, match="expected 7 values, got 6"):
        cage.motion(other, str(path), force=True)
    assert len(cage.Plan.load(s, path)) == len(p)
    # The same scene after its obstacles moved: the file says what it was made for.
    moved = tmp_path / "manus-door.toml"
    src = cage.scenes.path("manus-door")
    moved.write_text(src.read_text().replace("xyz = [-0.05, -0.85, 1.2]", "xyz = [-0.06, -0.85, 1.2]")
                     .replace('"../', f'"{src.parent.parent}/'))
    changed = cage.Scene.load(moved)
    with pytest.raises(cage.PlanFileError, match="as it was then"):
        cage.Plan.load(changed, path)
    # The CLI: one sentence, exit 2, nothing simulated.
    r = subprocess.run([CAGE_BIN, "simulate", "panda-drawer", str(path)], capture_output=True, text=True)
    assert r.returncode == 2 and want in r.stderr and "SUCCESS" not in r.stdout, (r.stdout, r.stderr)


def test_experiments_show_progress_in_python(manus, monkeypatch, capsys):
    """progress=True: a tqdm bar when tqdm is installed, else a line on sys.stderr counting
    the trials (what a notebook shows); progress=False: nothing."""
    import sys

    s, g = manus
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)  # as if tqdm were not installed
    cage.experiment(s, g, trials=12, seed=0, progress=True)
    err = capsys.readouterr().err
    assert "cage.experiment: trials 12/12 (100%)" in err, err
    cage.experiment(s, g, trials=12, seed=0, progress=False)
    assert capsys.readouterr().err == ""
    cage.place(s, g, top=2, grid=(2, 2, 1), progress=True)
    assert "cage.place: trials 4/4 (100%)" in capsys.readouterr().err


def test_a_task_of_moves_needs_no_grasp_set_even_where_the_seed_cannot_cage(tmp_path):
    """Only move stages: no grasp set is grown (none written beside the scene), so a scene
    whose seed grasp cannot cage still plans its moves, from Python and from `cage task`."""
    import subprocess

    from conftest import CAGE_BIN

    src = cage.scenes.path("wam-easy")
    text = src.read_text().replace('"../', f'"{src.parent.parent}/')
    # The seed grasp 30 cm off the handle: it cages nothing.
    seed_line = "xyz = [0.04398018, -0.030478322, -0.001259001]"
    assert seed_line in text, "wam-easy's seed grasp is where this test expects"
    text = text.replace(seed_line, "xyz = [0.34398018, -0.030478322, -0.001259001]")
    text += '\n[[stages]]\nkind = "move"\nto = [0.3, -0.5, 0.0, 1.2, 0.0, 0.3, 0.0]\n\n[[stages]]\nkind = "move"\nto = "home"\n'
    scene_file = tmp_path / "moves.toml"
    scene_file.write_text(text)
    s = cage.Scene.load(scene_file)
    with pytest.raises(cage.CageError):
        cage.GraspSet.generate(s, size=20, contact_size=10)  # the seed does not cage
    t = cage.task(s)
    assert t["status"] == "solved" and t["valid"], t["reason"]
    assert {seg["kind"] for seg in t["segments"]} == {"free"}
    r = subprocess.run([CAGE_BIN, "task", str(scene_file), "-o", str(tmp_path / "traj.json")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert not list(tmp_path.glob("*.grasps.json")), "no grasp set was grown"
