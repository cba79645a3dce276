"""Planning from many Python threads at once, and Ctrl-C during an experiment."""
import json
import signal
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import cage
from conftest import scene_path


@pytest.fixture(scope="module")
def manus():
    s = cage.Scene.load(scene_path("manus-door"))
    return s, cage.GraspSet.load(s, scene_path("manus-door").with_suffix(".grasps.json"))


def key(p):
    return (p.status, p.q.tobytes(), p.rho.tobytes(), p.grasp_index.tobytes(), p.stats["expansions"])


def test_eight_threads_on_one_scene_plan_as_serial_calls_do(manus):
    s, g = manus
    jobs = [(planner, seed) for planner in ("discrete", "randomized") for seed in range(8)]
    # Deterministic budgets (expansions, no time limit), so that a busy machine cannot
    # change a plan.
    run = lambda job: cage.plan(s, g, planner=job[0], seed=job[1], time_limit=0.0, max_expansions=3000)
    serial = [key(run(j)) for j in jobs]
    with ThreadPoolExecutor(max_workers=8) as pool:
        parallel = [key(p) for p in pool.map(run, jobs)]
    assert parallel == serial
    assert sum(k[0] == "solved" for k in serial) >= 8
    # The other objects shared across threads too: batch queries and validation.
    qs = np.tile(s.home, (64, 1))
    with ThreadPoolExecutor(max_workers=8) as pool:
        verdicts = list(pool.map(lambda _: s.in_collision_batch(qs).tolist(), range(8)))
    assert all(v == verdicts[0] for v in verdicts)


def test_ctrl_c_during_an_experiment_keeps_the_records_and_resumes(tmp_path, sigint):
    s = cage.Scene.load(scene_path("wam-easy"))
    g = cage.GraspSet.load(s, scene_path("wam-easy").with_suffix(".grasps.json"))
    out = tmp_path / "exp"
    # About 3 s of work on the development machine (1.9 s with a 1,500-expansion cap, which
    # became too short once the planners got faster), interrupted after 1 s.
    kw = dict(trials=40, time_limit=0.0, max_expansions=4000, seed=5, planners=["discrete", "fixed"])
    timer = threading.Timer(1.0, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            cage.experiment(s, g, out=out, **kw)
            pytest.fail("the experiment finished before the interrupt; make it longer")
    finally:
        timer.cancel()
    kept = [json.loads(l) for l in (out / "records.jsonl").read_text().splitlines()]
    assert 0 < len(kept) < 80
    records, _ = cage.experiment(s, g, out=out, resume=True, **kw)
    rows = records.to_dict("records") if hasattr(records, "to_dict") else records
    lines = [json.loads(l) for l in (out / "records.jsonl").read_text().splitlines()]
    assert len(rows) == len(lines) == 80
    assert len({(r["trial"], r["planner"]) for r in lines}) == 80
