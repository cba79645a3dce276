"""Physics execution from Python and the CLI: `cage.simulate` and `cage simulate`."""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import cage
from conftest import scene_path


@pytest.fixture(scope="module")
def drawer() -> cage.Scene:
    return cage.Scene.load(str(scene_path("panda-drawer")))


def test_a_planned_drawer_opens_in_physics(drawer: cage.Scene) -> None:
    out = cage.simulate(drawer, planner="discrete")
    assert out["success"], out["reason"]
    assert abs(out["final_rho"][0] - 0.3) < 0.02
    tr = out["trace"]
    n = tr["t"].shape[0]
    assert n > 100 and tr["rho"].shape == (n, 1) and tr["rho_plan"].shape == (n, 1)
    # The drawer followed the plan along the way, not only at the end.
    assert np.max(np.abs(tr["rho"] - tr["rho_plan"])) < 0.05
    assert np.all(np.diff(tr["t"]) > 0)


def test_a_plan_object_and_an_offset_base(drawer: cage.Scene) -> None:
    p = cage.plan(drawer, planner="discrete")
    assert cage.simulate(drawer, plan=p)["success"]
    # 10 cm farther from the handle (the drawer is along +x of the base): it fails.
    far = cage.simulate(drawer, plan=p, offset=[-0.10, 0.0, 0.0])
    assert not far["success"] and "stopped at" in far["reason"]


def test_bad_settings_are_value_errors(drawer: cage.Scene) -> None:
    with pytest.raises(ValueError, match="damping"):
        cage.simulate(drawer, settings={"damping": -1.0})
    with pytest.raises(ValueError, match="no planned joint"):
        cage.simulate(drawer, settings={"effort": {"elbow": 3.0}})


def test_base_error_study_beside_the_fixed_plan(drawer: cage.Scene) -> None:
    studies = cage.simulate(drawer, base_error=True, draws=10, closed_loop=True)
    assert [(s["planner"], s["closed_loop"]) for s in studies] == [
        ("discrete", False),
        ("discrete", True),
        ("fixed", False),
        ("fixed", True),
    ]
    for s in studies:
        assert s["nominal"]["success"]
        assert sum(b["draws"] for b in s["bands"]) == 10
        assert set(s["survived"]) == {"x_plus", "x_minus", "y_plus", "y_minus", "yaw_plus", "yaw_minus"}
    assert studies[1]["replan_median"] > 0


def test_cli_simulate(tmp_path: pathlib.Path) -> None:
    exe = os.environ.get("CAGE_BIN", "cage")
    scene = str(scene_path("panda-drawer"))
    r = subprocess.run([exe, "--format", "json", "simulate", scene], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["success"]
    r = subprocess.run([exe, "-q", "simulate", scene, "--offset", "-0.1", "0", "0"], capture_output=True, text=True)
    assert r.returncode == 1 and "FAILED" in r.stdout, r.stdout + r.stderr
    r = subprocess.run([exe, "simulate", scene, "--damping", "-2"], capture_output=True, text=True)
    assert r.returncode == 2 and "damping" in r.stderr, r.stderr
    # A plan file written by `cage plan` plays the same way; an existing output is kept.
    plan = tmp_path / "p.json"
    subprocess.run([exe, "-q", "plan", scene, "-o", str(plan)], check=True, capture_output=True)
    out = tmp_path / "o.json"
    r = subprocess.run([exe, "-q", "simulate", scene, str(plan), "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["success"]
    r = subprocess.run([exe, "-q", "simulate", scene, str(plan), "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "--force" in r.stderr


def test_experiment_records_whether_plans_execute(drawer: cage.Scene) -> None:
    records, summary = cage.experiment(drawer, trials=4, planners=["discrete", "fixed"], simulate=True)
    rows = records.to_dict("records") if hasattr(records, "to_dict") else records
    for r in rows:
        v = r.get("executes")
        present = v is not None and not (isinstance(v, float) and v != v)  # NaN in a DataFrame
        assert present == (r["status"] == "solved")
    assert "executes in physics" in summary["markdown"]
    assert all(p["executes"] is not None for p in summary["planners"])
