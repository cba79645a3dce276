"""Bad input raises a subclass of cage.CageError that names the file, element and value."""
import numpy as np
import pytest

import cage
from conftest import scene_path


def write_scene(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


GOOD = scene_path("puma-cupboard").read_text()
ASSETS = scene_path("puma-cupboard").parent


def variant(tmp_path, old, new):
    text = GOOD.replace("../", str(ASSETS.parent) + "/")
    assert old in text, old
    return write_scene(tmp_path, text.replace(old, new))


def test_missing_file_is_an_os_error():
    with pytest.raises(cage.CageIOError) as e:
        cage.Scene.load("/nonexistent/scene.toml")
    assert isinstance(e.value, OSError) and "/nonexistent/scene.toml" in str(e.value)


def test_unknown_key(tmp_path):
    with pytest.raises(cage.SceneError, match="stepp"):
        cage.Scene.load(variant(tmp_path, "step = 0.05", "stepp = 0.05"))


def test_unknown_link(tmp_path):
    with pytest.raises(cage.UnknownNameError, match="claw_grsp") as e:
        cage.Scene.load(variant(tmp_path, 'tip_link = "claw_grasp"', 'tip_link = "claw_grsp"'))
    assert isinstance(e.value, LookupError)


def test_non_finite(tmp_path):
    with pytest.raises(cage.InvalidValueError, match="NaN") as e:
        cage.Scene.load(variant(tmp_path, "xyz = [0.75, 0.0, 0.45]", "xyz = [0.75, nan, 0.45]"))
    assert isinstance(e.value, ValueError) and "object.pose.xyz" in str(e.value)


def test_start_out_of_range(tmp_path):
    with pytest.raises(cage.InvalidValueError, match="cupboard_hinge"):
        cage.Scene.load(variant(tmp_path, "start = [0.0]", "start = [-1.0]"))


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name=")
    with pytest.raises(cage.UrdfError, match="bad.urdf"):
        cage.RobotModel.from_urdf(bad, "a", "b")


def test_wrong_arguments():
    s = cage.Scene.load(scene_path("puma-cupboard"))
    with pytest.raises(cage.InvalidValueError, match="expected 6"):
        s.in_collision(np.zeros(5))
    with pytest.raises(cage.InvalidValueError, match="NaN"):
        s.robot.fk(np.array([0, 0, np.nan, 0, 0, 0.0]))
    with pytest.raises(cage.InvalidValueError, match="cupboard_hinge"):
        s.in_collision(np.zeros(6), np.array([3.0]))
    with pytest.raises(cage.InvalidValueError, match="rigid"):
        s.robot.fk(np.zeros(6), np.ones((4, 4)))
    with pytest.raises(cage.InvalidValueError, match="4x4"):
        s.robot.fk(np.zeros(6), np.eye(3))
    with pytest.raises(cage.InvalidValueError):
        s.robot.fk_batch(np.zeros((3, 5)))
