r"""Internal and zero dynamics, and the minimum-phase verdict.

In the normal form the internal dynamics are :math:`\dot\eta = q(\xi, \eta)`;
the zero dynamics are :math:`\dot\eta = q(0, \eta)`, the motion that keeps the
output identically zero (Isidori 1995, §4.3).  The system is *locally minimum
phase* at an equilibrium :math:`\eta^*` of the zero dynamics if that
equilibrium is locally asymptotically stable; by Lyapunov's indirect method
this holds when every eigenvalue of :math:`\partial q(0,\eta)/\partial\eta` at
:math:`\eta^*` has negative real part, fails when one has positive real part,
and is undecided by the linearisation otherwise (critical case).

When no complementary coordinates were found, the eigenvalues come from the
transmission zeros of the Jacobian linearisation at the equilibrium (they are
the eigenvalues of the linearised zero dynamics when the relative degree of
the linearisation equals the nonlinear one); the result says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..systems.affine import AffineSystem
from .generic import exceeds_size
from .normal_form import NormalForm, normal_form

__all__ = ["ZeroDynamics", "zero_dynamics"]

#: Relative margin on the real parts of eigenvalues below which a verdict is "undecided".
EIG_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class ZeroDynamics:
    r"""Internal and zero dynamics of a system.

    Attributes
    ----------
    dimension : int
        :math:`n - \sum r_i`.
    internal : sympy.ImmutableMatrix or None
        :math:`q(\xi, \eta)`.
    equations : sympy.ImmutableMatrix or None
        :math:`q(0, \eta)`.
    eta : tuple of sympy.Symbol
    equilibria : list of dict
        Equilibria :math:`\eta^*` found (numeric values).
    eigenvalues : numpy.ndarray or None
        Of the linearised zero dynamics at the first equilibrium.
    minimum_phase : bool or None
        True / False / None (undecided).
    reason : str
        Why the verdict is what it is.
    method : str
        ``"normal form"`` or ``"transmission zeros of the Jacobian linearisation"``.
    """

    dimension: int
    internal: sp.ImmutableMatrix | None
    equations: sp.ImmutableMatrix | None
    eta: tuple[sp.Symbol, ...]
    equilibria: list[dict[str, float]] = field(default_factory=list)
    eigenvalues: np.ndarray | None = None
    minimum_phase: bool | None = None
    reason: str = ""
    method: str = "normal form"

    def __str__(self) -> str:
        lines = [f"zero dynamics (dimension {self.dimension}, {self.method})"]
        if self.equations is not None:
            lines += [f"  d{s}/dt = {e}" for s, e in zip(self.eta, self.equations)]
        verdict = {True: "locally minimum phase", False: "not minimum phase", None: "undecided"}[self.minimum_phase]
        lines.append(f"  {verdict}: {self.reason}")
        return "\n".join(lines)


def _verdict(eigs: np.ndarray) -> tuple[bool | None, str]:
    if eigs.size == 0:
        return True, "no zero dynamics"
    scale = max(1.0, float(np.max(np.abs(eigs))))
    re = eigs.real
    shown = ", ".join(f"{complex(e).real:.4g}{complex(e).imag:+.4g}j" for e in eigs)
    if np.all(re < -EIG_TOL * scale):
        return True, f"all eigenvalues of the linearised zero dynamics have negative real part ({shown})"
    if np.any(re > EIG_TOL * scale):
        return False, f"an eigenvalue of the linearised zero dynamics has positive real part ({shown})"
    return None, (f"eigenvalues on the imaginary axis ({shown}): the linearisation does not decide "
                  "stability (critical case); a Lyapunov or centre-manifold argument is needed")


def _equilibria(eqs: sp.ImmutableMatrix, eta: tuple[sp.Symbol, ...]) -> list[dict[sp.Symbol, sp.Expr]]:
    if all(e.is_polynomial(*eta) and sp.Poly(e, *eta).total_degree() <= 1 for e in eqs):
        A, b = sp.linear_eq_to_matrix(list(eqs), list(eta))
        if A.det() != 0:
            sol = A.LUsolve(b)
            return [dict(zip(eta, sol))]
    if sum(sp.count_ops(e) for e in eqs) > 300:
        return []
    try:
        sols = sp.solve(list(eqs), list(eta), dict=True)
    except (NotImplementedError, ValueError):
        return []
    real = []
    for s in sols:
        if len(s) == len(eta) and all(v.is_real is not False for v in s.values()):
            real.append(s)
    zero = {e: sp.Integer(0) for e in eta}
    real.sort(key=lambda s: 0 if all(sp.simplify(s[e]) == 0 for e in eta) else 1)
    return real or ([zero] if all(sp.simplify(e.subs(zero)) == 0 for e in eqs) else [])


def zero_dynamics(system: AffineSystem, *, nf: NormalForm | None = None) -> ZeroDynamics:
    r"""Internal and zero dynamics with equilibria, eigenvalues and a minimum-phase verdict.

    Parameters
    ----------
    system : AffineSystem
    nf : NormalForm, optional
        A normal form already computed for ``system``.

    Examples
    --------
    >>> from fblin import AffineSystem
    >>> s = AffineSystem(["x1", "x2", "x3"], ["x2", "x3 - x1", "-2*x3 + x1"], ["0", "1", "0"], "x1")
    >>> zd = zero_dynamics(s)
    >>> zd.dimension, zd.minimum_phase
    (1, True)
    >>> zd.eigenvalues
    array([-2.])
    """
    nf = nf or normal_form(system)
    dim = system.n - sum(nf.relative_degree)
    eta = nf.eta_symbols
    if dim == 0:
        return ZeroDynamics(0, None, None, (), [], np.zeros(0), True, "no zero dynamics (relative degree n)")
    if nf.internal is None:
        return _from_linearization(system, dim, nf)
    eqs = sp.ImmutableMatrix(nf.internal.subs({s: 0 for s in nf.xi_symbols}))
    numeric_eqs = sp.ImmutableMatrix(eqs.subs(system.params))
    eqs_display = sp.ImmutableMatrix([sp.expand(e) if not exceeds_size(e, 200) else e for e in eqs])
    equilibria = _equilibria(numeric_eqs, eta)
    if not equilibria:
        return ZeroDynamics(dim, nf.internal, eqs_display, eta, [], None, None,
                            "no equilibrium of the zero dynamics was found by SymPy", "normal form")
    eq0 = equilibria[0]
    jac = numeric_eqs.jacobian(list(eta)).subs(eq0)
    free = jac.free_symbols
    eq_list = [{s.name: complex(v).real if sp.sympify(v, strict=True).is_number else str(v) for s, v in e.items()}
               for e in equilibria]
    if free:
        return ZeroDynamics(dim, nf.internal, eqs_display, eta, eq_list, None, None,
                            f"parameters {sorted(s.name for s in free)} have no values; eigenvalues not computed")
    eigs = np.linalg.eigvals(np.array(jac.evalf(), dtype=float))
    mp, reason = _verdict(eigs)
    where = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in eq_list[0].items())
    return ZeroDynamics(dim, nf.internal, eqs_display, eta, eq_list, eigs, mp, f"at eta* = ({where}): {reason}")


def _from_linearization(system: AffineSystem, dim: int, nf: NormalForm) -> ZeroDynamics:
    import control

    from .linearization import linearize

    x0 = [0.0] * system.n
    try:
        lin = linearize(system, x0)
    except Exception as exc:  # noqa: BLE001 - reported to the user as the reason
        return ZeroDynamics(dim, None, None, (), [], None, None,
                            f"{nf.eta_method}; and the origin is not usable for linearisation: {exc}",
                            "transmission zeros of the Jacobian linearisation")
    zeros = np.asarray(control.zeros(lin), dtype=complex) if system.is_siso else np.zeros(0)
    if zeros.size != dim:
        return ZeroDynamics(dim, None, None, (), [], zeros, None,
                            f"{nf.eta_method}; the linearisation at the origin has {zeros.size} zeros instead of "
                            f"{dim} (its relative degree differs), so it cannot decide",
                            "transmission zeros of the Jacobian linearisation")
    mp, reason = _verdict(zeros)
    return ZeroDynamics(dim, None, None, (), [], zeros, mp, f"at the origin: {reason}",
                        "transmission zeros of the Jacobian linearisation")
