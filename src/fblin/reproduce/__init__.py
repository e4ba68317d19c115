"""Reproductions of the source papers' headline results, one module per paper.

Each is run by ``fblin reproduce NAME [--out DIR] [--quick]`` and returns a
:class:`~fblin.reproduce.base.Reproduction`.  The registry maps the command
names to ``module:function`` so that nothing heavy is imported until one runs.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

from ..exceptions import DimensionError
from .base import Claim as Claim
from .base import Reproduction as Reproduction

__all__ = ["REPRODUCTIONS", "run", "Claim", "Reproduction"]

#: command name -> "module:function" (module relative to this package)
REPRODUCTIONS: dict[str, str] = {
    "robenack-arm": "robenack:run_arm",
    "robenack-crane": "robenack:run_crane",
    "elobaid": "elobaid:run",
    "floren-ident": "floren_ident:run",
    "floren-control": "floren_control:run",
    "mihaly": "mihaly:run",
}


def _resolve(name: str) -> Callable[..., Reproduction]:
    if name not in REPRODUCTIONS:
        raise DimensionError(f"reproduction {name!r} does not exist; choose one of {sorted(REPRODUCTIONS)}")
    module, func = REPRODUCTIONS[name].split(":")
    return getattr(importlib.import_module(f".{module}", __name__), func)


def run(name: str, out_dir: str | Path | None = None, *, quick: bool = False) -> Reproduction:
    """Run reproduction ``name``, writing into ``out_dir`` (default ``out/<name>``)."""
    target = Path(out_dir) if out_dir is not None else Path("out") / name
    return _resolve(name)(target, quick=quick)
