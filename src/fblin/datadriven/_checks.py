"""Argument checks shared by the modules of :mod:`fblin.datadriven` (messages name the argument)."""

from __future__ import annotations

import math
import operator
from typing import Any

import numpy as np

from ..exceptions import DimensionError
from ..ident.nlss import NLSSModel
from .errors import ControllerDesignError


def positive(value: Any, name: str, hint: str = "") -> float:
    """``value`` as a positive finite float, else :class:`ControllerDesignError`."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ControllerDesignError(f"{name}: expected a positive number, got {value!r}") from None
    if not (math.isfinite(out) and out > 0.0):
        raise ControllerDesignError(f"{name}: expected a positive finite number, got {value!r}{hint}")
    return out


def count(value: Any, name: str, minimum: int, error: type[Exception] = DimensionError) -> int:
    """``value`` as an integer ``>= minimum`` (bools refused)."""
    if isinstance(value, (bool, np.bool_)):
        raise error(f"{name}: expected an integer >= {minimum}, got {value!r}")
    try:
        out = operator.index(value)
    except TypeError:
        raise error(f"{name}: expected an integer >= {minimum}, got {value!r}") from None
    if out < minimum:
        raise error(f"{name}: expected an integer >= {minimum}, got {out}")
    return int(out)


def real_scalar(value: Any, name: str) -> float:
    """``value`` as a float: a real number or a 0-d/size-1 array, else :class:`DimensionError` (NaN allowed)."""
    if isinstance(value, float):
        return value
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(f"{name}: expected a real scalar, got {value!r}") from None
    if arr.size != 1 or arr.ndim > 1:
        raise DimensionError(f"{name}: expected a real scalar (one output of a SISO system), got shape {arr.shape}")
    return float(arr.reshape(()))


def nlss_model(model: Any, name: str = "model") -> NLSSModel:
    """``model`` if it is an :class:`~fblin.ident.NLSSModel`, else :class:`DimensionError`."""
    if not isinstance(model, NLSSModel):
        raise DimensionError(f"{name}: expected an fblin.ident.NLSSModel (Floren et al. eq 10), "
                             f"got {type(model).__name__}")
    return model


def state_vector(value: Any, name: str, nx: int) -> np.ndarray:
    """``value`` as a finite float vector of shape ``(nx,)``, else :class:`DimensionError`."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise DimensionError(f"{name}: expected a real vector of shape ({nx},), got {value!r}") from None
    if arr.shape != (nx,):
        raise DimensionError(f"{name}: expected shape ({nx},) (the model order), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{name}: every entry must be finite (found NaN or inf)")
    return arr
