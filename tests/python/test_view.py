"""cage.view: the viser viewer loads in headless Chromium, shows the robot, and the slider
moves it (pixel-level checks); ports in use and missing extras are clear errors."""
import shutil
import socket

import numpy as np
import pytest

import cage
from conftest import scene_path

viser = pytest.importorskip("viser")
playwright = pytest.importorskip("playwright.sync_api")

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def wam():
    s = cage.Scene.load(scene_path("wam-easy"))
    g = cage.GraspSet.load(s, scene_path("wam-easy").with_suffix(".grasps.json"))
    p = cage.plan(s, g, planner="discrete")
    assert p.solved and p.valid
    return s, g, p


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.fail("chromium is not installed; scripts/test installs it (apt-get install chromium)")
    with playwright.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM,
                               args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        yield b
        b.close()


def shot(page, path):
    page.wait_for_timeout(2500)
    page.screenshot(path=str(path))
    from PIL import Image  # viser depends on imageio/pillow

    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def changed(a, b, tol=30):
    return np.abs(a - b).sum(axis=2) > tol


def test_the_viewer_shows_the_robot_and_the_slider_moves_it(wam, browser, tmp_path):
    s, g, p = wam
    with cage.view(s, plan=p, grasps=g, port=0) as v:
        assert v.frames == len(p) and v.url.startswith("http://127.0.0.1:")
        page = browser.new_page(viewport={"width": 900, "height": 700})
        page.goto(v.url)
        page.wait_for_selector("canvas", timeout=30000)
        first = shot(page, tmp_path / "first.png")
        # Not blank: much of the picture is not the page's background.
        background = first[5, first.shape[1] // 2]
        assert changed(first, background[None, None, :]).sum() > 20000
        # The robot is drawn: hiding it changes the picture where it stands.
        v.set_visible("robot", False)
        empty = shot(page, tmp_path / "empty.png")
        robot = changed(first, empty)
        assert robot.sum() > 2000, robot.sum()
        v.set_visible("robot", True)
        # The slider moves the robot: the last frame differs from the first, and where it
        # differs the robot was or now is.
        v.set_frame(v.frames - 1)
        assert v.frame == v.frames - 1
        last = shot(page, tmp_path / "last.png")
        moved = changed(first, last)
        assert moved.sum() > 500, moved.sum()
        robot_now = changed(last, empty)
        assert (moved & (robot | robot_now)).sum() > 0.5 * moved.sum()
        page.close()


def test_an_experiment_draws_placements_and_a_scene_alone_plays_nothing(wam):
    s, g, _ = wam
    records = [
        {"trial": 0, "x": 0.1, "y": 0.2, "yaw": 0.0, "planner": "fixed", "status": "solved"},
        {"trial": 1, "x": 0.2, "y": 0.2, "yaw": 0.5, "planner": "discrete", "status": "solved"},
        {"trial": 2, "x": 0.3, "y": 0.2, "yaw": 0.5, "planner": "discrete", "status": "no_solution"},
    ]
    with cage.view(s, experiment=records, port=0) as v:
        assert v.frames == 1
    with pytest.raises(cage.InvalidValueError, match="without `status`"):
        cage.view(s, experiment=[{"trial": 0, "x": 0, "y": 0, "yaw": 0, "planner": "fixed"}], port=0)


def test_a_port_in_use_is_an_error_not_another_port(wam):
    s, _, _ = wam
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(cage.CageIOError, match=f"127.0.0.1:{port}.*port=0"):
            cage.view(s, port=port)


def test_bad_plans_are_refused(wam, tmp_path):
    s, _, p = wam
    with pytest.raises(cage.InvalidValueError, match="expected a cage.Plan"):
        cage.view(s, plan=3.5, port=0)
    other = cage.Scene.load(scene_path("manus-door"))
    with pytest.raises(cage.CageError, match="q"):
        cage.view(other, plan=p, port=0)
    with pytest.raises(cage.CageIOError):
        cage.view(s, plan=tmp_path / "missing.json", port=0)


def test_view_without_viser_names_the_extra(wam, hide_module):
    s, _, _ = wam
    hide_module("viser")
    with pytest.raises(cage.MissingDependencyError, match=r"pip install 'cage\[view\]'"):
        cage.view(s, port=0)


def test_cage_view_ends_with_a_sigterm_and_leaves_no_child(tmp_path):
    """`cage view` hands over to Python; a supervisor's SIGTERM to the `cage` process must end
    the viewer too (nothing left serving the port)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from conftest import CAGE_BIN

    env = dict(os.environ, CAGE_PYTHON=sys.executable)
    p = subprocess.Popen([str(CAGE_BIN), "view", "manus-door", "--port", "0"], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        seen = []
        for line in p.stdout:  # viser prints its banner first
            seen.append(line)
            if line.startswith("cage view:") or len(seen) > 100:
                break
        assert "cage view: manus-door at http://" in line, ("".join(seen), p.stderr.read() if p.poll() is not None else "")
        url = line.split(" at ")[1].split()[0]
        port = int(url.rsplit(":", 1)[1].strip("/"))
        children = [int(d) for d in os.listdir("/proc") if d.isdigit()
                    and open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()[1] == str(p.pid)]
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=20)
        for c in children:
            assert not os.path.exists(f"/proc/{c}"), f"child {c} of cage view outlived it"
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) != 0:
                    break
            time.sleep(0.1)
        else:
            pytest.fail(f"port {port} still served after cage view ended")
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
