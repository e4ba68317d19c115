r"""Lie derivatives, relative degree and linearising feedback by Taylor-mode AD: :class:`TaylorLie`.

The symbolic route differentiates :math:`h` along :math:`f` :math:`r` times and
the expressions swell (for the mass chain they grow exponentially with the
number of masses).  :class:`TaylorLie` never builds them: it propagates
univariate Taylor polynomials of the trajectory of :math:`\dot x = f(x)`
through the operations of :math:`f` and :math:`h`, and first-order tangents
alongside, numerically at the given states.

Maths
-----
Let :math:`x(t) = \sum_k x_k t^k` solve :math:`\dot x = f(x)`, :math:`x(0)=x_0`.
Then :math:`(k+1)\,x_{k+1} = [f(x(t))]_k`, each coefficient of :math:`f(x(t))`
costing one sweep of Taylor arithmetic over the operations of :math:`f`, and

.. math::  L_f^k h(x_0) = k!\,[h(x(t))]_k .

Propagating tangents (dual numbers over the Taylor polynomials) seeded with
:math:`\dot x_0 = g_j(x_0)` gives the directional derivative of every
coefficient, hence :math:`L_{g_j}L_f^k h(x_0) = k!\,[\mathrm dh]_k`.  The
cost is :math:`O(K^2)` per nonlinear operation for order :math:`K` (the
convolutions), times :math:`1 + 2m` for the tangents -- polynomial in the
system size, where nested symbolic or forward-mode differentiation without CSE
grows exponentially.

Relative degree at :math:`x_0`: :math:`r_i` is the first :math:`k+1` with
:math:`L_{g_j}L_f^k h_i(x_0) \ne 0` for some :math:`j`, where "zero" means
:math:`|L_{g_j}L_f^k h_i| \le \mathrm{rtol}\cdot S_{ijk}`.  :math:`S_{ijk}`
is the *magnitude shadow* of the tangent: the same propagation run on
absolute values with every subtraction made an addition (seeded with
:math:`|g_j|`), i.e. the sum of the magnitudes of all terms that make up
:math:`L_{g_j}L_f^k h_i`.  The rounding error of the computed value is a
modest multiple of :math:`\varepsilon S` (running error analysis, Higham,
*Accuracy and Stability of Numerical Algorithms*, 2002, §3.3), so with the
default ``rtol = 1e-9`` a value is zero when it is below what cancellation of
its own terms could leave: exact structural zeros are 0.0 anyway, identities
such as :math:`\sin^2+\cos^2-1` leave :math:`\sim 10^{-16} S`.  The test is
invariant to scaling of :math:`h`, :math:`g` and time; a genuine value that
cancels to below ``1e-9`` of its terms is indistinguishable from zero in
double precision.  Limitation: :math:`g` is evaluated, not propagated, so a
cancellation inside :math:`g` itself (an entry that is an identity equal to
zero) is not seen by the shadow; simplify such entries first.

References
----------
A. Griewank and A. Walther, *Evaluating Derivatives*, 2nd ed., SIAM 2008, ch. 13.
K. Röbenack and J. Winkler, "LIEDRIVERS -- a toolbox for the efficient
computation of Lie derivatives based on ADOL-C", 2011; K. Röbenack,
"Automatic differentiation and nonlinear controller design by exact
linearization", Future Generation Computer Systems 21 (2005) 1372-1379.
A. Isidori, *Nonlinear Control Systems*, 3rd ed., §1.2 and §5.1.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from ..exceptions import DimensionError, RelativeDegreeError, SingularDecouplingError
from ..systems.affine import AffineSystem
from ._arrays import as_group, as_states
from .backends import CBackend, NumpyBackend
from .ccompile import find_compiler
from .tape import build_tape

__all__ = ["TaylorLie", "RTOL"]

#: default relative tolerance of the relative-degree test (see the module docstring)
RTOL = 1e-9

Backend = Literal["auto", "c", "numpy"]


class TaylorLie:
    r"""Numeric Lie derivatives and linearising feedback of an input-affine system by Taylor-mode AD.

    Parameters
    ----------
    system : AffineSystem
        Parameters with values are substituted; any other symbol is an error.
    backend : {"auto", "c", "numpy"}, default "auto"
        ``"c"`` generates and compiles C code for the system (cached on disk);
        ``"numpy"`` interprets the operations with NumPy; ``"auto"`` uses C when
        a compiler is found.
    relative_degree : sequence of int, optional
        The (vector) relative degree to use in :meth:`decoupling` and
        :meth:`feedback`.  Without it, it is determined at the given states
        (slower: two propagations to order ``n - 1``).
    use_cache : bool, default True
        Reuse a compiled library from the disk cache.

    Attributes
    ----------
    backend : str
        ``"c"`` or ``"numpy"``, the one in use.
    n, m, p : int

    Raises
    ------
    DimensionError
        For symbols without values or a bad ``relative_degree``.
    UnsupportedFunctionError
        For non-smooth or unknown functions in ``f`` or ``h``.
    CompilerError
        With ``backend="c"`` and no working compiler.

    Notes
    -----
    Shapes: one state ``x`` is ``(n,)``, a batch ``(B, n)``; every method
    returns arrays with a leading ``B`` axis exactly when given a batch.

    Examples
    --------
    >>> from fblin.systems.examples import mass_chain
    >>> tl = TaylorLie(mass_chain(2), backend="numpy")
    >>> tl.relative_degree([0.1, 0.2, 0.0, 0.0])
    (4,)
    >>> tl.lie_derivatives([0.1, 0.2, 0.0, 0.0], 2).round(6)
    array([[ 0.2   ,  0.    , -0.1001]])
    """

    def __init__(
        self,
        system: AffineSystem,
        *,
        backend: Backend = "auto",
        relative_degree: Sequence[int] | None = None,
        use_cache: bool = True,
    ) -> None:
        if not isinstance(system, AffineSystem):
            raise DimensionError(f"system: expected an AffineSystem, got {type(system).__name__}")
        if backend not in ("auto", "c", "numpy"):
            raise DimensionError(f"backend: expected 'auto', 'c' or 'numpy', got {backend!r}")
        sys = system.subs()
        free = sorted(s.name for s in sys.parameters)
        if free:
            raise DimensionError(
                f"system: parameters {free} have no value; give them values with AffineSystem.subs() or params="
            )
        self.system = sys
        self.n, self.m, self.p = sys.n, sys.m, sys.p
        self._r = None if relative_degree is None else self._check_r(relative_degree)
        tape = build_tape([*sys.f, *sys.h], sys.states)
        if backend == "auto":
            backend = "c" if find_compiler() else "numpy"
        if backend == "c":
            self._impl: CBackend | NumpyBackend = CBackend(tape, sys.g, sys.states, use_cache=use_cache)
        else:
            self._impl = NumpyBackend(tape, sys.g, sys.states)
        self.backend: str = self._impl.name
        self.tape = tape

    def __repr__(self) -> str:
        return f"TaylorLie({self.system!r}, backend={self.backend!r}, relative_degree={self._r})"

    # ------------------------------------------------------------------ checks
    def _check_r(self, r: Sequence[int]) -> tuple[int, ...]:
        rr = tuple(r) if not isinstance(r, int) else (r,)
        if len(rr) != self.p or not all(isinstance(k, (int, np.integer)) and 1 <= k <= self.n for k in rr):
            raise DimensionError(
                f"relative_degree: expected {self.p} integer(s) between 1 and n = {self.n}, got {r!r}"
            )
        return tuple(int(k) for k in rr)

    @staticmethod
    def _check_order(order: Any) -> int:
        if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or order < 0:
            raise DimensionError(f"order: expected a non-negative integer, got {order!r}")
        return int(order)

    # ------------------------------------------------------------------ Lie derivatives
    def lie_derivatives(self, x: Any, order: int) -> np.ndarray:
        r""":math:`L_f^k h_i(x)` for :math:`k = 0..\mathrm{order}`.

        Parameters
        ----------
        x : array_like, shape (n,) or (B, n)
        order : int

        Returns
        -------
        ndarray, shape (p, order+1) or (B, p, order+1)
        """
        order = self._check_order(order)
        X, batched = as_states(x, self.n)
        lf, _ = self._impl.lie(X, order, -1)
        return lf if batched else lf[0]

    def lgl(self, x: Any, order: int) -> np.ndarray:
        r""":math:`L_{g_j} L_f^k h_i(x)` for :math:`k = 0..\mathrm{order}`.

        Returns
        -------
        ndarray, shape (p, m, order+1) or (B, p, m, order+1)
        """
        order = self._check_order(order)
        X, batched = as_states(x, self.n)
        _, lt = self._impl.lie(X, order, order)
        return lt if batched else lt[0]

    # ------------------------------------------------------------------ relative degree
    def _relative_degrees(self, X: np.ndarray, rtol: float) -> np.ndarray:
        """``(B, p)`` relative degrees; RelativeDegreeError names the first state without one."""
        n = self.n
        _, lgl = self._impl.lie(X, n - 1, n - 1)          # (B, p, m, n)
        _, scale = self._impl.shadow(X, n - 1, n - 1)
        nonzero = (np.abs(lgl) > rtol * scale).any(axis=2)  # (B, p, k)
        found = nonzero.any(axis=2)
        if not found.all():
            b, i = np.argwhere(~found)[0]
            raise RelativeDegreeError(
                f"output {i} has no relative degree <= n = {n} at x = {X[b].tolist()}: "
                f"L_g L_f^k h_{i} vanishes there for k = 0..{n - 1} (relative to rtol = {rtol:g})"
            )
        return nonzero.argmax(axis=2) + 1

    def relative_degree(self, x: Any, *, rtol: float = RTOL) -> tuple[int, ...]:
        r"""The (vector) relative degree at one state.

        Parameters
        ----------
        x : array_like, shape (n,)
        rtol : float, default 1e-9
            A value :math:`L_{g_j}L_f^k h_i` counts as zero when it is at most
            ``rtol`` times the sum of the magnitudes of its terms (see the
            module docstring).

        Returns
        -------
        tuple of int
            One entry per output.

        Raises
        ------
        RelativeDegreeError
            If for an output :math:`L_g L_f^k h` vanishes for all :math:`k < n`.
        """
        xa = np.asarray(x, dtype=float)
        if xa.shape != (self.n,):
            raise DimensionError(f"x: expected shape ({self.n},) (one state), got {xa.shape}")
        return tuple(int(k) for k in self._relative_degrees(xa[None, :], rtol)[0])

    def _resolve_r(self, X: np.ndarray) -> tuple[int, ...]:
        if self._r is not None:
            return self._r
        R = self._relative_degrees(X, RTOL)
        if (R != R[0]).any():
            b = int(np.argmax((R != R[0]).any(axis=1)))
            raise RelativeDegreeError(
                f"the relative degree differs between states: {tuple(R[0])} at state 0, {tuple(R[b])} at state {b}; "
                "pass relative_degree= to TaylorLie to fix it"
            )
        return tuple(int(k) for k in R[0])

    # ------------------------------------------------------------------ decoupling and feedback
    def decoupling(self, x: Any) -> np.ndarray:
        r"""The decoupling matrix :math:`D_{ij} = L_{g_j} L_f^{r_i - 1} h_i(x)`.

        Returns
        -------
        ndarray, shape (p, m) or (B, p, m)
        """
        X, batched = as_states(x, self.n)
        r = self._resolve_r(X)
        _, lt = self._impl.lie(X, max(r), max(r) - 1)
        D = np.stack([lt[:, i, :, ri - 1] for i, ri in enumerate(r)], axis=1)
        return D if batched else D[0]

    def feedback(self, x: Any, v: Any) -> np.ndarray:
        r"""The linearising feedback :math:`u = D(x)^{-1}(v - b(x))`, :math:`b_i = L_f^{r_i} h_i`.

        With it, :math:`y_i^{(r_i)} = v_i`.

        Parameters
        ----------
        x : array_like, shape (n,) or (B, n)
        v : array_like, shape (p,) or (B, p)
            The new input; a scalar (or ``(B,)``) when ``p == 1``.

        Returns
        -------
        ndarray, shape (m,) or (B, m)

        Raises
        ------
        DimensionError
            For wrong shapes, or ``p != m`` (no square decoupling matrix).
        SingularDecouplingError
            Naming the first state where :math:`D` is singular.
        RelativeDegreeError
            Without a fixed ``relative_degree``, if it is undefined or differs
            between the states.
        """
        if self.p != self.m:
            raise DimensionError(
                f"feedback: needs as many outputs as inputs for a square decoupling matrix; p = {self.p}, m = {self.m}"
            )
        X, batched = as_states(x, self.n)
        V = as_group(v, self.p, X.shape[0], batched, "v")
        r = self._resolve_r(X)
        U, status = self._impl.feedback(X, V, r)
        if status:
            raise SingularDecouplingError(
                f"the decoupling matrix L_g L_f^(r-1) h (r = {r}) is singular at x = {X[status - 1].tolist()}"
            )
        return U if batched else U[0]
