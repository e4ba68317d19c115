r"""Switching surfaces of piecewise plants, for event location in continuous runs.

A plant whose right-hand side contains ``Piecewise``, ``Heaviside``, ``sign``,
``Abs``, ``Min`` or ``Max`` is smooth only away from the surfaces
:math:`s(x) = 0` where a branch changes.  :func:`switching_surfaces` lists
them (``lhs - rhs`` of each relational condition, the argument of the
one-argument functions, ``a - b`` of ``Min``/``Max``); :func:`fblin.sim.simulate`
locates their zero crossings with ``solve_ivp`` events and restarts the
integrator there, so no step straddles a switch.

Examples
--------
>>> import sympy as sp
>>> from fblin import AffineSystem
>>> s = AffineSystem(["x1", "x2"], ["x2", "-Piecewise((2*x1, x1 > 1), (x1, True))"], ["0", "1"], "x1")
>>> switching_surfaces(s.f)
(x1 - 1,)
"""

from __future__ import annotations

from typing import Any

import sympy as sp

__all__ = ["switching_surfaces"]


def switching_surfaces(exprs: Any) -> tuple[sp.Expr, ...]:
    """Expressions :math:`s(x)` whose sign changes select a branch of ``exprs`` (deduplicated, in order found)."""
    items = list(exprs) if isinstance(exprs, (sp.MatrixBase, list, tuple)) else [sp.sympify(exprs, strict=True)]
    found: list[sp.Expr] = []

    def add(e: sp.Expr) -> None:
        e = sp.sympify(e, strict=True)
        if e.free_symbols and e not in found and -e not in found:
            found.append(e)

    for expr in items:
        for node in sp.preorder_traversal(expr):
            if isinstance(node, sp.Piecewise):
                for _, cond in node.args:
                    for rel in _relationals(cond):
                        add(rel.lhs - rel.rhs)
            elif isinstance(node, (sp.Heaviside, sp.sign, sp.Abs)):
                add(node.args[0])
            elif isinstance(node, (sp.Min, sp.Max)):
                args = node.args
                for i in range(len(args)):
                    for j in range(i + 1, len(args)):
                        add(args[i] - args[j])
    return tuple(found)


def _relationals(cond: Any) -> list[sp.core.relational.Relational]:
    if isinstance(cond, sp.core.relational.Relational):
        return [cond]
    if isinstance(cond, sp.logic.boolalg.BooleanFunction):
        return [r for a in cond.args for r in _relationals(a)]
    return []
