r"""Everything the analytical theory says about a system, in one report.

:func:`analyze` runs relative degree, normal form, zero dynamics, linearising
feedback and (single input) exact linearisability, catching the answers
"not defined" and "not found" as part of the report rather than as errors.
:meth:`AnalysisReport.to_dict` is the JSON schema of ``fblin analyze --json``;
every expression is a string in SymPy syntax that :func:`sympy.parse_expr`
reads back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from ..exceptions import RelativeDegreeError, SingularDecouplingError
from ..systems.affine import AffineSystem
from .feedback import LinearizingFeedback, linearizing_feedback
from .linearisability import LinearizabilityResult, exact_linearizability
from .normal_form import NormalForm, normal_form
from .relative_degree import OutputChain, as_point, output_chain, singular_set, vector_relative_degree
from .zero_dynamics import ZeroDynamics, zero_dynamics

__all__ = ["AnalysisReport", "analyze"]

#: From this state dimension on, linearisability is computed with numeric parameter values.
_SYMBOLIC_LIMIT = 5


def _s(e: Any) -> str | None:
    if e is None:
        return None
    if isinstance(e, sp.MatrixBase):
        return sp.sstr(e.tolist()) if 1 not in e.shape else sp.sstr(list(e))
    return sp.sstr(e)


@dataclass(frozen=True, eq=False)
class AnalysisReport:
    """The results of :func:`analyze` (see the module docstring)."""

    system: AffineSystem
    point: dict[str, float] | None
    relative_degree: int | tuple[int, ...] | None
    relative_degree_message: str
    chains: tuple[OutputChain, ...]
    singular_set: list[sp.Expr]
    normal_form: NormalForm | None
    feedback: LinearizingFeedback | None
    zero_dynamics: ZeroDynamics | None
    linearizability: LinearizabilityResult | None
    notes: list[str] = field(default_factory=list)

    # -------------------------------------------------------------- JSON
    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dictionary (the schema of ``fblin analyze --json``)."""
        s = self.system
        siso = s.is_siso
        r = self.relative_degree
        nf, zd, lin = self.normal_form, self.zero_dynamics, self.linearizability
        lie = [[_s(e) for e in c.lie[: (c.r + 1 if c.r else len(c.lie))]] for c in self.chains]
        if nf is not None:
            decoupling = _s(nf.beta.expr)
        else:
            decoupling = None
        return {
            "name": s.name,
            "states": [x.name for x in s.states],
            "inputs": [u.name for u in s.inputs],
            "outputs": [_s(e) for e in s.h],
            "parameters": {k.name: v for k, v in s.params.items()},
            "point": self.point,
            "relative_degree": (list(r) if isinstance(r, tuple) else r),
            "relative_degree_message": self.relative_degree_message,
            "singular_set": [_s(e) for e in self.singular_set],
            "lie_derivatives": lie[0] if siso or s.p == 1 else lie,
            "decoupling": decoupling,
            "normal_form": None if nf is None else {
                "coordinates": [_s(e) for e in nf.coordinates],
                "coordinate_names": [z.name for z in nf.z],
                "alpha": _s(nf.alpha.expr),
                "beta": _s(nf.beta.expr),
                "alpha_z": _s(nf.alpha_z),
                "beta_z": _s(nf.beta_z),
                "eta_method": nf.eta_method,
                "singular_set": [_s(e) for e in nf.singular_set],
                "inverse": None if nf.inverse is None else _s(nf.inverse.expr),
                "dynamics": None if nf.dynamics is None else [_s(e) for e in nf.dynamics],
            },
            "linearizing_feedback": None if self.feedback is None else _s(self.feedback.u.expr),
            "zero_dynamics": None if zd is None else {
                "dimension": zd.dimension,
                "equations": None if zd.equations is None else [_s(e) for e in zd.equations],
                "equilibria": zd.equilibria,
                "eigenvalues": None if zd.eigenvalues is None else [
                    [float(complex(e).real), float(complex(e).imag)] for e in zd.eigenvalues],
                "minimum_phase": zd.minimum_phase,
                "reason": zd.reason,
                "method": zd.method,
            },
            "exact_linearizable": None if lin is None else lin.exact_linearizable,
            "controllability_rank": None if lin is None else lin.rank,
            "controllability_rank_at_point": None if lin is None else lin.rank_at,
            "involutive": None if lin is None else lin.involutive,
            "restricted_linearizable": None if lin is None else lin.restricted_linearizable,
            "omega": None if lin is None or lin.omega is None else _s(lin.omega.expr),
            "flat_output": None if lin is None or lin.flat_output is None else _s(lin.flat_output.expr),
            "linearizability_message": None if lin is None else lin.message,
            "notes": list(self.notes),
        }

    # -------------------------------------------------------------- text
    def __str__(self) -> str:
        d = self.to_dict()
        s = self.system
        out = [f"fblin analysis of {s.name or 'system'}", "=" * 40, str(s), ""]
        if self.point:
            out.append("point: " + ", ".join(f"{k}={v:g}" for k, v in self.point.items()))
        r = d["relative_degree"]
        out.append(f"relative degree: {r if r is not None else 'not defined'}")
        if self.relative_degree_message:
            out.append(f"  {self.relative_degree_message}")
        for c in self.chains:
            label = f"h{c.index + 1}" if s.p > 1 else "h"
            for k, e in enumerate(c.lie[: (c.r + 1 if c.r else len(c.lie))]):
                out.append(f"  L_f^{k} {label} = {e}")
        out.append("singular set: " + (" = 0, ".join(d["singular_set"]) + " = 0" if d["singular_set"] else "none"))
        nf = self.normal_form
        if nf is not None:
            out += ["", str(nf)]
            out.append(f"  eta from: {nf.eta_method}")
            if nf.inverse is not None:
                out.append(f"  inverse: x = {nf.inverse}")
            else:
                out.append("  inverse: not found in closed form by SymPy")
        if self.feedback is not None:
            out += ["", f"linearising feedback: {self.feedback}"]
        if self.zero_dynamics is not None:
            out += ["", str(self.zero_dynamics)]
        if self.linearizability is not None:
            out += ["", str(self.linearizability)]
        if self.notes:
            out += ["", "notes:"] + [f"  - {n}" for n in self.notes]
        return "\n".join(out)

    def to_latex(self) -> str:
        """A LaTeX summary: Lie derivatives, normal form, feedback."""
        parts = []
        for c in self.chains:
            for k, e in enumerate(c.lie[: (c.r + 1 if c.r else len(c.lie))]):
                parts.append(rf"L_f^{{{k}}} h_{{{c.index + 1}}} &= {sp.latex(e)}")
        if self.normal_form is not None:
            nf = self.normal_form
            parts += [rf"{sp.latex(z)} &= {sp.latex(e)}" for z, e in zip(nf.z, nf.coordinates)]
            if nf.dynamics is not None:
                parts += [rf"\dot{{{sp.latex(z)}}} &= {sp.latex(e)}" for z, e in zip(nf.z, nf.dynamics)]
        if self.feedback is not None:
            parts.append(rf"u &= {self.feedback.u.latex()}")
        return r"\begin{aligned}" + r"\\ ".join(parts) + r"\end{aligned}"

    def _repr_latex_(self) -> str:
        return f"${self.to_latex()}$"


def _mechanical_note(system: AffineSystem, r: int) -> str | None:
    """Lisitano et al. (2016), App. B: input and output at different degrees of freedom."""
    n = system.n
    if n % 2 or not system.is_siso:
        return None
    N = n // 2
    xs = system.states
    if any(system.f[i] != xs[N + i] for i in range(N)) or any(system.g[i, 0] != 0 for i in range(N)):
        return None
    h = system.h[0]
    if h not in xs[:N]:
        return None
    out_dof = xs.index(h)
    in_dofs = [i for i in range(N) if system.g[N + i, 0] != 0]
    if out_dof in in_dofs:
        return None
    return (f"mechanical system: the output is the position of DOF {out_dof + 1} but the input acts at DOF(s) "
            f"{[i + 1 for i in in_dofs]}, so the relative degree is {r} instead of 2: the feedback differentiates "
            "the forces of the DOFs in between, which fails for non-smooth forces there "
            "(Lisitano et al. 2016, Appendix B)")


def analyze(system: AffineSystem, *, at: Any = None) -> AnalysisReport:
    """Run the whole analysis of ``system``; optionally check the relative degree at ``at``.

    Parameters
    ----------
    system : AffineSystem
    at : sequence or mapping, optional
        A point of interest :math:`x_0`.

    Returns
    -------
    AnalysisReport

    Examples
    --------
    >>> from fblin import AffineSystem
    >>> rep = analyze(AffineSystem(["x1", "x2"], ["x2", "-x1**3"], ["0", "1"], "x1"))
    >>> rep.to_dict()["relative_degree"], rep.to_dict()["linearizing_feedback"]
    (2, 'v + x1**3')
    """
    point = None if at is None else {s.name: float(v) for s, v in as_point(system, at).items()}
    notes: list[str] = []
    chains = tuple(output_chain(system, i) for i in range(system.p))
    lin = None
    if system.m != 1:
        notes.append("exact (input-state) linearisability is tested for single-input systems only")
    elif system.n >= _SYMBOLIC_LIMIT and system.params:
        lin = exact_linearizability(system.subs(), at=at)
        notes.append(f"exact linearisability computed with the numeric parameter values (n = {system.n} >= "
                     f"{_SYMBOLIC_LIMIT}: symbolic determinants of R(x) in {len(system.params)} parameters swell)")
    else:
        lin = exact_linearizability(system, at=at)
    try:
        r_vec = vector_relative_degree(system)
    except (RelativeDegreeError, SingularDecouplingError) as exc:
        return AnalysisReport(system, point, None, str(exc), chains, [], None, None, None, lin, notes)
    r: int | tuple[int, ...] = r_vec[0] if system.is_siso else r_vec
    message = ""
    if at is not None:
        try:
            vector_relative_degree(system, at=at)
        except (RelativeDegreeError, SingularDecouplingError) as exc:
            message = str(exc)
    sing = singular_set(system)
    nf = normal_form(system) if system.m == system.p else None
    fb = linearizing_feedback(system) if system.m == system.p else None
    zd = zero_dynamics(system, nf=nf) if nf is not None else None
    if system.is_siso:
        note = _mechanical_note(system, r_vec[0])
        if note:
            notes.append(note)
        if r_vec[0] < system.n:
            notes.append(f"partial linearisation: relative degree {r_vec[0]} < n = {system.n}, internal dynamics "
                         f"of dimension {system.n - r_vec[0]} remain")
    if message:
        return AnalysisReport(system, point, None, message, chains, sing, nf, fb, zd, lin, notes)
    return AnalysisReport(system, point, r, message, chains, sing, nf, fb, zd, lin, notes)
