"""Array aliases and the one shape convention.

A state is ``(n,)``; a batch of states is ``(B, n)``; a trajectory is
``(n, N)`` with time last.  No column vectors.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeAlias, Union

import numpy as np
import numpy.typing as npt
import sympy as sp

FloatArray: TypeAlias = npt.NDArray[np.float64]
ArrayLike: TypeAlias = npt.ArrayLike
SymbolLike: TypeAlias = Union[str, sp.Symbol]
ExprLike: TypeAlias = Union[str, int, float, sp.Expr]
ParamMap: TypeAlias = Mapping[Any, float]
