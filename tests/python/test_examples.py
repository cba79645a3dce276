"""The Python examples users copy (examples/*.py) run as documented."""
import subprocess
import sys

import pytest

from conftest import REPO


def run(*args, timeout=300):
    r = subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=REPO)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


def test_view_plan_plans_records_and_serves(tmp_path):
    pytest.importorskip("viser")
    out = run(REPO / "examples/view_plan.py", "manus-door", "--port", "0", "--seconds", "0",
              "--record", tmp_path / "plan.rrd")
    assert "manus-door: solved" in out and "viewer: http://127.0.0.1:" in out
    assert (tmp_path / "plan.rrd").stat().st_size > 0


def test_own_robot_builds_a_scene_in_code_and_plans():
    out = run(REPO / "examples/own_robot.py")
    assert "seed grasp cages: True" in out
    assert "plan: solved" in out and "valid=True" in out


def test_placement_map_on_ray_writes_a_resumable_folder(tmp_path):
    pytest.importorskip("ray")
    args = [REPO / "examples/placement_map_ray.py", "panda-drawer", "--trials", "12", "--cpus", "2",
            "--time-limit", "0.5", "--out", tmp_path / "map"]
    out = run(*args)
    assert "Table I" in out and "stand at" in out
    assert len((tmp_path / "map" / "records.jsonl").read_text().splitlines()) == 36
    # Run again: everything is done already, nothing is added or repeated.
    run(*args)
    assert len((tmp_path / "map" / "records.jsonl").read_text().splitlines()) == 36
