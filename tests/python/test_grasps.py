"""Grasp sets and the caging tests from Python."""
import numpy as np
import pytest

import cage
from conftest import scene_path


@pytest.fixture(scope="module")
def puma():
    return cage.Scene.load(scene_path("puma-cupboard"))


def test_cage_test_verdicts(puma):
    v = puma.cage_test(puma.seed_grasp)
    assert v["caged"] and not v["starts_in_collision"] and v["escaped"] is None
    assert len(v["directions"]) == 2 and all(d["blocked_at"] is not None for d in v["directions"])
    lo, hi = v["extent"][0]
    assert lo < 0.0 < hi
    away = puma.seed_grasp @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -0.1], [0, 0, 0, 1.0]])
    v = puma.cage_test(away)
    assert not v["caged"] and v["escaped"] is not None
    assert puma.robust_test(puma.seed_grasp, seed=3)
    assert not puma.contact_test(puma.seed_grasp)


def test_generate_save_load(puma, tmp_path):
    g = cage.GraspSet.generate(puma, seed=4, size=60, contact_size=20, threads=2)
    assert len(g) >= 40 and len(g.contact) > 0
    assert g.poses.shape == (len(g), 4, 4) and g.contact.dtype == np.int64
    st = g.stats
    assert st["kept"] == len(g) and st["caging"] >= st["kept"]
    # Each contact grasp is one at the configuration it was grown at; each grasp cages there.
    for k in g.contact:
        rho = g.configurations[g.origins[k, 0]]
        assert puma.contact_test(g.poses[k], rho=rho)
    for k in range(len(g)):
        assert puma.cage_test(g.poses[k], rho=g.configurations[g.origins[k, 0]])["caged"]
    p = tmp_path / "g.json"
    g.save(p)
    back = cage.GraspSet.load(puma, p)
    np.testing.assert_allclose(back.poses, g.poses, atol=1e-12)
    np.testing.assert_array_equal(back.contact, g.contact)
    one = cage.GraspSet.generate(puma, seed=4, size=60, contact_size=20, threads=1)
    np.testing.assert_array_equal(one.poses, g.poses)
    other = cage.Scene.load(scene_path("manus-door"))
    with pytest.raises(cage.GraspFileError, match="other hand or object geometry"):
        cage.GraspSet.load(other, p)


def test_bad_seed_grasp_is_refused(tmp_path):
    text = scene_path("puma-cupboard").read_text().replace("../", str(scene_path("puma-cupboard").parent.parent) + "/")
    text = text.replace("[seed_grasp]\nxyz = [0.0, 0.0, 0.0]", "[seed_grasp]\nxyz = [0.1, 0.0, 0.0]")
    p = tmp_path / "s.toml"
    p.write_text(text)
    s = cage.Scene.load(p)
    with pytest.raises(cage.InvalidValueError, match="does not cage"):
        cage.GraspSet.generate(s, size=10)
