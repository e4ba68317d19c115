"""Reference: Mihaly, Şuşcă, Sim, Dobra — robust feedback linearisation, numeric example eqs 22-25."""

from __future__ import annotations

import sympy as sp

import fblin

X1, X2 = sp.symbols("x1 x2", real=True)


def test_eq24_full_relative_degree_and_identity_map():
    """Eq 24: r = n = 2 and z = Phi(x) = (h, L_f h) = (x1, x2), a global diffeomorphism."""
    s = fblin.load_model("mihaly_mass_spring")
    nf = fblin.normal_form(s)
    assert nf.relative_degree == (2,)
    assert nf.coordinates == (X1, X2)
    assert nf.singular_set == []
    assert nf.inverse is not None


def test_eq25_nominal_law():
    """Eq 25: u = (v + k1 x1 + k2 x1^3)/m."""
    s = fblin.load_model("mihaly_mass_spring")
    fb = fblin.linearizing_feedback(s)
    k1, k2, m = (sp.Symbol(n, real=True) for n in ("k1", "k2", "m"))
    assert sp.simplify(fb.u.expr - (fb.v[0] + k1 * X1 + k2 * X1**3) / m) == 0
