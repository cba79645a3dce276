import os
import pathlib
import sysconfig

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENES = REPO / "assets" / "scenes"
# The CLI under test: the test command sets CAGE_BIN to the binary it built.
CAGE_BIN = os.environ.get("CAGE_BIN", str(REPO / "target" / "release" / "cage"))
SCENE_NAMES = ["wam-easy", "wam-harder", "puma-cupboard", "manus-door", "panda-drawer", "panda-lever-door"]


def scene_path(name: str) -> pathlib.Path:
    return SCENES / f"{name}.toml"


def erd_share() -> pathlib.Path:
    """The folder that holds example-robot-data (the `package://example-robot-data` root)."""
    share = pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share"
    if not (share / "example-robot-data" / "robots").is_dir():
        pytest.fail(f"example-robot-data not installed under {share}; run scripts/test")
    return share


@pytest.fixture(scope="session")
def share() -> pathlib.Path:
    return erd_share()


@pytest.fixture
def hide_module(monkeypatch):
    """hide_module("viser") makes cage's optional imports of that package fail, as when
    the extra that brings it is not installed."""
    import importlib

    import cage

    real = importlib.import_module
    hidden = set()

    def fake(name, *a, **k):
        if name.split(".")[0] in hidden:
            raise ImportError(f"No module named '{name}'")
        return real(name, *a, **k)

    monkeypatch.setattr(cage._extras.importlib, "import_module", fake)
    return hidden.add


@pytest.fixture
def sigint():
    """Python's own SIGINT handler for the test, whatever the suite was started with: a
    background job (`./scripts/test &`) inherits SIGINT ignored, and a raised SIGINT would
    then never reach Python."""
    import signal

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)
