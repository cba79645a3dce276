"""The typed usage file runs (mypy --strict checks it in scripts/test)."""
import sys

from conftest import REPO

sys.path.insert(0, str(REPO / "tests" / "typing"))
import usage  # noqa: E402


def test_typed_usage_runs():
    out = usage.tour()
    assert out["status"] == "solved" and out["steps"] > 1
    assert out["caged"] is True
    assert "no-such-scene" in out["missing"]


def test_typed_playback_tour_runs():
    out = usage.tour_of_playback()
    assert "manus-door" in out["names"] and out["kind"] == "plan"
    assert out["frames"] > 1 and out["grasps"] > 10
