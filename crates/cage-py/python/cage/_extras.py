"""Optional dependencies (the wheel's extras) and the error raised when one is missing."""
from __future__ import annotations

import importlib
from types import ModuleType

from ._cage import CageError


class MissingDependencyError(CageError, ImportError):
    """A feature needs a package that is not installed (an extra of the wheel)."""


def need(module: str, extra: str, feature: str) -> ModuleType:
    """Imports `module`, or raises MissingDependencyError naming the extra that brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise MissingDependencyError(
            f"{feature} needs the Python package `{module.split('.')[0]}`, which is not installed "
            f"({e}); install it with: pip install 'cage[{extra}]'"
        ) from None
