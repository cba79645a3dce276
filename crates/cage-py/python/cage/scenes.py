"""The bundled scenes, shipped inside the package: ``cage.scenes.path("wam-easy")``.

Entry points: :func:`names` (the bundled scene names), :func:`path` (a scene's file),
:func:`load` (a bundled scene as a :class:`cage.Scene`), :func:`root` (the assets folder).
"""
from __future__ import annotations

import pathlib

from . import _cage


def root() -> pathlib.Path:
    """The folder holding ``scenes/``, ``robots/`` and ``objects/``: inside the installed
    package, or the source tree's ``assets/`` when cage runs from a checkout."""
    here = pathlib.Path(__file__).resolve().parent
    for candidate in (here / "assets", here.parents[3] / "assets" if len(here.parents) > 3 else None):
        if candidate is not None and (candidate / "scenes").is_dir():
            return candidate
    raise _cage.CageIOError(f"the bundled scenes are missing from {here / 'assets'} (a broken install?)")


def names() -> list[str]:
    """The bundled scenes' names, sorted."""
    return sorted(p.stem for p in (root() / "scenes").glob("*.toml"))


def path(name: str) -> pathlib.Path:
    """The scene file of the bundled scene `name` (e.g. "wam-easy")."""
    p = root() / "scenes" / f"{name}.toml"
    if not p.is_file():
        raise _cage.UnknownNameError(f"no bundled scene `{name}`; the bundled scenes are: {', '.join(names())}")
    return p


def load(name: str) -> "_cage.Scene":
    """The bundled scene `name`, loaded."""
    return _cage.Scene.load(path(name))
