"""Shape checks shared by the numeric entry points of :mod:`fblin.autodiff`.

A state is ``(n,)``, a batch of states ``(B, n)``; further arguments (such as
the new input ``v``) are ``(k,)`` for all states or ``(B, k)`` per state, and a
scalar (or ``(B,)``) is accepted when ``k == 1``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import DimensionError

__all__ = ["as_states", "as_group"]


def as_states(x: Any, n: int, name: str = "x") -> tuple[np.ndarray, bool]:
    """``x`` as a C-contiguous float64 array ``(B, n)`` and whether it was a batch."""
    xa = np.asarray(x, dtype=float)
    if xa.ndim not in (1, 2) or xa.shape[-1] != n:
        raise DimensionError(f"{name}: expected shape ({n},) or (B, {n}), got {xa.shape}")
    batched = xa.ndim == 2
    return np.ascontiguousarray(xa if batched else xa[None, :]), batched


def as_group(value: Any, k: int, B: int, batched: bool, name: str) -> np.ndarray:
    """An argument group as float64 ``(1, k)`` (same for every state) or ``(B, k)``."""
    va = np.asarray(value, dtype=float)
    if k == 1 and (va.ndim == 0 or (batched and va.shape == (B,))):
        va = va.reshape(-1, 1)
    if va.shape == (k,):
        va = va[None, :]
    if va.ndim != 2 or va.shape[1] != k or va.shape[0] not in ((1, B) if batched else (1,)):
        expected = f"({k},) or ({B}, {k})" if batched else f"({k},)"
        raise DimensionError(f"{name}: expected shape {expected}, got {np.shape(value)}")
    return np.ascontiguousarray(va)
