"""Lazy import of optional dependencies with an install hint."""

from __future__ import annotations

import importlib
from types import ModuleType

from .exceptions import MissingDependencyError


def import_optional(name: str, extra: str) -> ModuleType:
    """Import module ``name`` or raise :class:`MissingDependencyError`.

    Parameters
    ----------
    name : str
        Module to import, e.g. ``"matplotlib.pyplot"``.
    extra : str
        The fblin extra that installs it, e.g. ``"plot"``.
    """
    try:
        return importlib.import_module(name)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise MissingDependencyError(
            f"{name!r} is needed for this feature but is not installed; "
            f"install it with: pip install 'fblin[{extra}]'"
        ) from exc
