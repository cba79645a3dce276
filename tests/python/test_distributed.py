"""cage.experiment(executor="ray"): the same records as the local run, retried failures,
nothing lost or duplicated, clear errors when Ray or the cluster is missing."""
import json
import math

import pytest

import cage
from conftest import scene_path

ray = pytest.importorskip("ray")

KW = dict(trials=100, time_limit=0.0, max_expansions=300, seed=4)


@pytest.fixture(scope="module")
def manus():
    s = cage.Scene.load(scene_path("manus-door"))
    g = cage.GraspSet.load(s, scene_path("manus-door").with_suffix(".grasps.json"))
    return s, g


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def norm(records):
    """Records as dicts without wall time (NaN from a DataFrame's missing cells as None)."""
    rows = records.to_dict("records") if hasattr(records, "to_dict") else list(records)
    out = []
    for r in rows:
        out.append({k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items() if k != "seconds"})
    return sorted(out, key=lambda r: (r["trial"], r["planner"]))


@pytest.fixture(scope="module")
def local(manus):
    s, g = manus
    return norm(cage.experiment(s, g, **KW)[0])


def test_ray_records_equal_the_local_run(manus, cluster, local):
    s, g = manus
    records, summary = cage.experiment(s, g, executor="ray", **KW)
    assert len(local) == 300
    assert norm(records) == local
    assert sum(p["successes"] for p in summary["planners"]) == sum(r["status"] == "solved" for r in local)


@pytest.mark.parametrize("kind", ["raise", "exit"])
def test_a_failed_task_is_retried_and_nothing_is_lost_or_duplicated(manus, cluster, local, tmp_path, kind):
    s, g = manus
    marker = tmp_path / "failed-once"
    ex = cage.distributed.RayExecutor(shard_size=10, fault={"trial": 37, "marker": str(marker), "kind": kind})
    records, _ = cage.experiment(s, g, executor=ex, out=tmp_path / "exp", **KW)
    assert marker.exists()  # the failure happened, and the retry then ran the shard
    assert norm(records) == local
    lines = [json.loads(l) for l in (tmp_path / "exp" / "records.jsonl").read_text().splitlines()]
    assert len(lines) == 300
    assert len({(r["trial"], r["planner"]) for r in lines}) == 300


def test_a_run_cut_short_keeps_its_records_and_resumes(manus, cluster, local, tmp_path):
    s, g = manus
    ray_ex = cage.distributed.RayExecutor(shard_size=10)

    def dies_after_three(spec, trials):
        for k, batch in enumerate(ray_ex(spec, trials)):
            if k == 3:
                raise RuntimeError("the cluster went away")
            yield batch

    out = tmp_path / "exp"
    with pytest.raises(RuntimeError, match="went away"):
        cage.experiment(s, g, executor=dies_after_three, out=out, **KW)
    kept = (out / "records.jsonl").read_text().splitlines()
    assert len(kept) == 3 * 10 * 3
    records, _ = cage.experiment(s, g, executor="ray", out=out, resume=True, **KW)
    assert norm(records) == local
    assert len((out / "records.jsonl").read_text().splitlines()) == 300


def test_the_cluster_shut_down_mid_run_is_a_clear_error(manus, tmp_path):
    s, g = manus
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    ex = cage.distributed.RayExecutor(shard_size=5)

    def shut_down_after_one(spec, trials):
        for k, batch in enumerate(ex(spec, trials)):
            yield batch
            if k == 0:
                ray.shutdown()

    out = tmp_path / "exp"
    with pytest.raises(cage.CageError, match="records received so far are kept|cluster"):
        cage.experiment(s, g, executor=shut_down_after_one, out=out, **KW)
    assert len((out / "records.jsonl").read_text().splitlines()) >= 5 * 3


def test_an_executor_that_returns_wrong_records_is_refused(manus, tmp_path):
    s, g = manus
    kw = {**KW, "trials": 6}

    def twice(spec, trials):
        recs = cage.run_shard(s, g, spec["options"], trials[:2])
        yield recs
        yield recs[:3]

    with pytest.raises(cage.InvalidValueError, match="came back twice"):
        cage.experiment(s, g, executor=twice, out=tmp_path / "a", **kw)
    assert len((tmp_path / "a" / "records.jsonl").read_text().splitlines()) == 6

    def half(spec, trials):
        yield cage.run_shard(s, g, spec["options"], trials[:3])

    with pytest.raises(cage.InvalidValueError, match="without records for 3 of 6 trials.*resume=True"):
        cage.experiment(s, g, executor=half, out=tmp_path / "b", **kw)

    def moved(spec, trials):
        recs = cage.run_shard(s, g, spec["options"], trials)
        yield [{**r, "x": r["x"] + 1.0} for r in recs]

    with pytest.raises(cage.InvalidValueError, match="not at its placement"):
        cage.experiment(s, g, executor=moved, **kw)
    with pytest.raises(cage.InvalidValueError, match="unknown executor `spark`"):
        cage.experiment(s, g, executor="spark", **kw)
    with pytest.raises(cage.InvalidValueError, match="outside the experiment"):
        cage.run_shard(s, g, json.dumps({"trials": 2, "seed": 1}), [5])


def test_ray_missing_names_the_extra(manus, hide_module):
    s, g = manus
    hide_module("ray")
    with pytest.raises(cage.MissingDependencyError, match=r"pip install 'cage\[ray\]'"):
        cage.experiment(s, g, executor="ray", **KW)
