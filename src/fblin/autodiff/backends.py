r"""The two evaluators behind :class:`fblin.autodiff.TaylorLie`: compiled C and pure NumPy.

Both expose the same methods on batches of states ``X`` of shape ``(B, n)``:

``lie(X, K, KT)``
    ``lf`` ``(B, p, K+1)`` with :math:`L_f^k h_i` and ``lt`` ``(B, p, m, KT+1)``
    with :math:`L_{g_j} L_f^k h_i`;
``shadow(X, K, KT)``
    the same with ``lt`` replaced by the magnitude shadows of the tangents
    (the sums of absolute values of the terms; a scale for their rounding
    error);
``g(X)``
    ``(B, n, m)``;
``feedback(X, V, r)``
    ``(U, status)``: ``U`` ``(B, m)`` solves :math:`D(x_b) u_b = v_b - b(x_b)`;
    ``status`` is 0, or ``1 + b`` for the first state with a singular
    decoupling matrix.
"""

from __future__ import annotations

import ctypes

import numpy as np
import sympy as sp

from ..symbolic.codegen import NumericFunction
from .ccompile import build_library
from .tape import Tape
from .taylor_c import emit_taylor_source
from .taylor_numpy import propagate

__all__ = ["CBackend", "NumpyBackend"]

_P, _I, _L = ctypes.c_void_p, ctypes.c_int, ctypes.c_long
#: a pivot of the decoupling matrix below this times its largest entry counts as singular
PIVOT_TOL = 1e-14


class NumpyBackend:
    """Taylor propagation interpreted in Python, vectorised over the batch with NumPy."""

    name = "numpy"

    def __init__(self, tape: Tape, g: sp.MatrixBase, states: tuple[sp.Symbol, ...]) -> None:
        self.tape = tape
        self.n, self.m = g.shape
        self.p = len(tape.outputs) - self.n
        self._g = NumericFunction(sp.ImmutableMatrix(g), states)

    def g(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(self._g(X), dtype=float).reshape(X.shape[0], self.n, self.m)

    def lie(self, X: np.ndarray, K: int, KT: int) -> tuple[np.ndarray, np.ndarray]:
        return propagate(self.tape, X, self.g(X), K, KT)

    def shadow(self, X: np.ndarray, K: int, KT: int) -> tuple[np.ndarray, np.ndarray]:
        return propagate(self.tape, X, np.abs(self.g(X)), K, KT, shadow=True)

    def feedback(self, X: np.ndarray, V: np.ndarray, r: tuple[int, ...]) -> tuple[np.ndarray, int]:
        K = max(r)
        lf, lt = self.lie(X, K, K - 1)
        b = np.stack([lf[:, i, ri] for i, ri in enumerate(r)], axis=1)
        D = np.stack([lt[:, i, :, ri - 1] for i, ri in enumerate(r)], axis=1)
        big = np.abs(D).max(axis=(1, 2))
        if self.m == 1:
            bad = D[:, 0, 0] == 0.0
        else:
            s = np.linalg.svd(D, compute_uv=False)
            bad = ~(s[:, -1] > PIVOT_TOL * big)
        if bad.any():
            return np.empty((X.shape[0], self.m)), int(np.argmax(bad)) + 1
        y = np.broadcast_to(V, b.shape) - b
        return np.linalg.solve(D, y[..., None])[..., 0], 0


class CBackend:
    """Taylor propagation in C generated for the system, compiled once and called via ctypes."""

    name = "c"

    def __init__(self, tape: Tape, g: sp.MatrixBase, states: tuple[sp.Symbol, ...], *,
                 use_cache: bool = True) -> None:
        self.tape = tape
        self.n, self.m = g.shape
        self.p = len(tape.outputs) - self.n
        self.source = emit_taylor_source(tape, g, states)
        lib = build_library(self.source, use_cache=use_cache)
        self._lib = lib
        for name in ("fb_lie_batch", "fb_shadow_batch"):
            getattr(lib, name).argtypes = [_L, _P, _I, _I, _P, _P]
            getattr(lib, name).restype = _I
        lib.fb_g_batch.argtypes = [_L, _P, _P]
        lib.fb_g_batch.restype = None
        lib.fb_feedback.argtypes = [_L, _P, _P, _L, _P, _P]
        lib.fb_feedback.restype = _L
        self._x_type = ctypes.c_double * self.n
        self._u_type = ctypes.c_double * self.m
        self._r_cache: dict[tuple[int, ...], ctypes.Array] = {}

    def g(self, X: np.ndarray) -> np.ndarray:
        out = np.empty((X.shape[0], self.n, self.m))
        self._lib.fb_g_batch(X.shape[0], X.ctypes.data, out.ctypes.data)
        return out

    def _run(self, fn_name: str, X: np.ndarray, K: int, KT: int) -> tuple[np.ndarray, np.ndarray]:
        B = X.shape[0]
        lf = np.empty((B, self.p, K + 1))
        lt = np.empty((B, self.p, self.m, max(KT + 1, 0)))
        status = getattr(self._lib, fn_name)(B, X.ctypes.data, K, KT, lf.ctypes.data, lt.ctypes.data or None)
        if status:
            raise MemoryError(f"{fn_name}: could not allocate the Taylor work space")
        return lf, lt

    def lie(self, X: np.ndarray, K: int, KT: int) -> tuple[np.ndarray, np.ndarray]:
        return self._run("fb_lie_batch", X, K, KT)

    def shadow(self, X: np.ndarray, K: int, KT: int) -> tuple[np.ndarray, np.ndarray]:
        return self._run("fb_shadow_batch", X, K, KT)

    def _r(self, r: tuple[int, ...]) -> ctypes.Array:
        arr = self._r_cache.get(r)
        if arr is None:
            arr = self._r_cache[r] = (ctypes.c_int * len(r))(*r)
        return arr

    def feedback(self, X: np.ndarray, V: np.ndarray, r: tuple[int, ...]) -> tuple[np.ndarray, int]:
        B = X.shape[0]
        if B == 1:  # one state: ctypes arrays avoid the (slow) ndarray.ctypes attribute
            u = self._u_type()
            status = self._lib.fb_feedback(1, self._x_type(*X[0].tolist()), (ctypes.c_double * self.p)(*V[0].tolist()),
                                           0, self._r(r), u)
            return np.frombuffer(u)[None, :], _checked(status)
        U = np.empty((B, self.m))
        vstride = self.p if V.shape[0] == B else 0
        status = self._lib.fb_feedback(B, X.ctypes.data, V.ctypes.data, vstride, self._r(r), U.ctypes.data)
        return U, _checked(status)


def _checked(status: int) -> int:
    if status < 0:
        raise MemoryError("fb_feedback: could not allocate the Taylor work space")
    return status
