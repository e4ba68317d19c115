"""What every reproduction returns: claims checked, metrics and figures written.

A reproduction module provides ``run(out_dir, *, quick=False) -> Reproduction``;
it writes ``metrics.json`` and PNG figures into ``out_dir`` and returns the
claims of the paper it checked, each with the measured value and the verdict.
``quick`` runs a shorter version of every claim (used by the default tests).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Claim", "Reproduction", "write_metrics"]


@dataclass(frozen=True)
class Claim:
    """One claim of a paper and whether the reproduction confirms it."""

    name: str
    passed: bool
    detail: str


@dataclass(frozen=True)
class Reproduction:
    """The outcome of one reproduction run."""

    name: str
    out_dir: Path
    claims: tuple[Claim, ...]
    metrics: dict[str, Any] = field(default_factory=dict)
    figures: tuple[Path, ...] = ()

    @property
    def success(self) -> bool:
        """True when every claim holds."""
        return all(c.passed for c in self.claims)

    def __str__(self) -> str:
        width = max((len(c.name) for c in self.claims), default=5)
        lines = [f"reproduction {self.name} -> {self.out_dir}", f"{'claim':<{width}}  ok   measured"]
        lines += [f"{c.name:<{width}}  {'yes' if c.passed else 'NO '}  {c.detail}" for c in self.claims]
        lines += [f"figure: {p}" for p in self.figures]
        lines.append(f"{sum(c.passed for c in self.claims)} of {len(self.claims)} claims reproduced")
        return "\n".join(lines)


def _jsonable(value: Any) -> Any:
    import numpy as np

    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None  # strict JSON has no NaN/Infinity: a missing or unbounded value
    if isinstance(value, Path):
        return str(value)
    return value


def write_metrics(out_dir: Path, name: str, metrics: dict[str, Any], claims: tuple[Claim, ...]) -> Path:
    """Write ``metrics.json`` (metrics plus the claims) into ``out_dir``; non-finite numbers become ``null``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "metrics.json"
    doc = {"reproduction": name, "metrics": _jsonable(metrics),
           "claims": [{"name": c.name, "passed": c.passed, "detail": c.detail} for c in claims]}
    path.write_text(json.dumps(doc, indent=2))
    return path
