"""cage.seed: seed grasps proposed from the hand and handle geometry, from Python: the best
proposal cages at the start and goal, passes the robustness test, and grows a grasp set
that cages; `cage seed --write` keeps the scene file's comments, and the scene it writes
plans with both relaxed planners."""
import os
import subprocess

import numpy as np
import pytest

import cage
from conftest import REPO, scene_path


@pytest.mark.parametrize("name", ["manus-door", "panda-drawer"])
def test_the_best_proposal_cages_and_plans(name):
    s = cage.Scene.load(scene_path(name))
    p = cage.seed(s, top=3)
    assert 1 <= len(p["candidates"]) <= 3
    assert p["tried"] > p["backed_off"] > 0 and p["caged"] >= p["robust"] >= p["reachable"] >= 1
    best = p["candidates"][0]
    g = best["grasp"]
    assert g.shape == (4, 4) and np.allclose(g[:3, :3] @ g[:3, :3].T, np.eye(3), atol=1e-9)
    assert s.cage_test(g)["caged"] and s.cage_test(g, rho=s.goal)["caged"]
    assert s.robust_test(g)
    assert 0.0 < best["coverage"] <= 1.0
    ranked = [(c["coverage"], c["robust"]) for c in p["candidates"]]
    assert ranked == sorted(ranked, key=lambda t: (-t[0], -t[1])) or len(ranked) == 1
    # Deterministic: the same call gives the same proposals.
    again = cage.seed(s, top=3)
    assert all(np.array_equal(a["grasp"], b["grasp"]) for a, b in zip(p["candidates"], again["candidates"]))


def test_cli_seed_write_keeps_comments_and_the_result_plans(tmp_path):
    src = scene_path("panda-drawer").read_text()
    text = src.replace("../robots/", f"{REPO}/assets/robots/").replace("../objects/", f"{REPO}/assets/objects/")
    scene = tmp_path / "drawer.toml"
    scene.write_text(text)
    cli = os.environ.get("CAGE_BIN", str(REPO / "target" / "release" / "cage"))
    r = subprocess.run([cli, "seed", str(scene), "--write", "--top", "1"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    new = scene.read_text()
    assert new != text
    # Every comment line of the file is still there.
    assert [l for l in text.splitlines() if l.startswith("#")] == [l for l in new.splitlines() if l.startswith("#")]
    s = cage.Scene.load(scene)
    assert not np.allclose(s.seed_grasp, cage.Scene.load(scene_path("panda-drawer")).seed_grasp)
    assert s.cage_test(s.seed_grasp)["caged"]
    grasps = cage.GraspSet.generate(s, seed=0)
    assert cage.plan(s, grasps, planner="discrete").solved
    assert "grasp cache no longer fits" in r.stderr
    # A bundled scene named by its name is never rewritten: the user is told how.
    bundled = scene_path("panda-drawer")
    before = bundled.read_bytes()
    r = subprocess.run([cli, "seed", "panda-drawer", "--write", "--top", "1"], capture_output=True,
                       text=True, cwd=tmp_path)
    assert r.returncode != 0 and "bundled scene" in r.stderr and "by its path" in r.stderr, r.stderr
    assert bundled.read_bytes() == before
    assert cage.plan(s, grasps, planner="randomized").solved


def test_a_scene_without_seed_grasp_gets_the_best_proposal(tmp_path):
    import re

    text = scene_path("manus-door").read_text()
    text = re.sub(r"\n\[seed_grasp\]\n(?:[a-z_]+ = [^\n]*\n)+", "\n", text)
    assert "[seed_grasp]" not in text
    text = text.replace('"../', f'"{REPO}/assets/')
    (tmp_path / "door.toml").write_text(text)
    s = cage.Scene.load(tmp_path / "door.toml")
    assert s.seed_proposed and not cage.Scene.load(scene_path("manus-door")).seed_proposed
    assert np.array_equal(s.seed_grasp, cage.seed(s, top=1)["candidates"][0]["grasp"])
    assert s.cage_test(s.seed_grasp)["caged"]
    assert s.check()["seed_grasp"]["proposed"] is True


def test_from_models_without_a_seed_grasp_proposes_one():
    assets = cage.scenes.root()
    robot = cage.RobotModel.from_urdf(
        assets / "robots/panda/panda.urdf", base_link="panda_link0", tip_link="panda_grasp",
        hand_links=["panda_grasp", "panda_hand", "panda_finger1", "panda_finger2"],
        preshape={"panda_finger_joint1": 0.014})
    pose = np.eye(4)
    pose[:3, :3] = [[-1, 0, 0], [0, -1, 0], [0, 0, 1]]
    pose[0, 3] = 0.75
    drawer = cage.ObjectModel.from_urdf(assets / "objects/drawer.urdf", joints=["drawer_slide"],
                                        handle_link="drawer_handle", pose=pose)
    home = [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
    s = cage.Scene.from_models(robot, drawer, start=[0.0], goal=[0.3], step=0.02, home=home)
    assert s.seed_proposed
    assert s.cage_test(s.seed_grasp)["caged"] and s.cage_test(s.seed_grasp, rho=s.goal)["caged"]
    grasps = cage.GraspSet.generate(s, seed=0)
    assert cage.plan(s, grasps, planner="discrete").solved
    given = cage.Scene.from_models(robot, drawer, start=[0.0], goal=[0.3], step=0.02, home=home,
                                   seed_grasp=s.seed_grasp)
    assert not given.seed_proposed


def test_a_preshape_range_is_searched_and_written(tmp_path):
    text = scene_path("panda-lever-door").read_text().replace('"../', f'"{REPO}/assets/')
    pre = "preshape = { panda_finger_joint1 = 0.0175 }"
    assert pre in text
    text = text.replace(pre, pre + "\npreshape_range = { panda_finger_joint1 = [0.012, 0.03] }")
    ranged = tmp_path / "ranged.toml"
    ranged.write_text(text)
    s = cage.Scene.load(ranged)
    p = cage.seed(s, top=20, preshapes=7)
    openings = {round(c["preshape"]["panda_finger_joint1"], 6) for c in p["candidates"]}
    assert len(openings) >= 2 and all(0.012 <= v <= 0.03 for v in openings), openings
    assert cage.seed(cage.Scene.load(scene_path("panda-drawer")), top=1)["candidates"][0]["preshape"] == {}
    # The CLI writes the best opening into [robot] preshape beside the seed, and the
    # written scene plans.
    text = text.replace(pre, "preshape = { panda_finger_joint1 = 0.013 }")
    scene = tmp_path / "lever.toml"
    scene.write_text(text)
    cli = os.environ.get("CAGE_BIN", str(REPO / "target" / "release" / "cage"))
    r = subprocess.run([cli, "seed", str(scene), "--write"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "preshape" in r.stderr
    new = cage.Scene.load(scene)
    assert "panda_finger_joint1 = 0.018" in scene.read_text()
    assert new.cage_test(new.seed_grasp)["caged"]
    assert cage.plan(new, cage.GraspSet.generate(new, seed=0), planner="discrete").solved
