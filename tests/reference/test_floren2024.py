"""Reference: Floren, Classens, Oomen, Noël — feedback linearisation of mechanical systems (§2, §4).

Eqs 6-8 (cubic mass-spring-damper), eq 9 (drawback D6), eq 23 with Table 1 and eq 25.
"""

from __future__ import annotations

import sympy as sp

import fblin

X1, X2 = sp.symbols("x1 x2", real=True)


def _sym(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def test_eq7_relative_degree_two():
    """Eq 7c: the input appears in the second derivative of y = x1, so rho = 2."""
    assert fblin.relative_degree(fblin.load_model("cubic_msd")) == 2


def test_eq8_linearizing_law():
    """Eq 8: u* = k_l x1 + c_l x2 + k_c x1^3 + m v (exact symbolic equality)."""
    s = fblin.load_model("cubic_msd")
    fb = fblin.linearizing_feedback(s)
    m, kl, cl, kc = (_sym(n) for n in ("m", "k_l", "c_l", "k_c"))
    expected = kl * X1 + cl * X2 + kc * X1**3 + m * fb.v[0]
    assert sp.expand(fb.u.expr - expected) == 0


def test_eq9_drawback_d6_output_with_lambda():
    """Eq 9: with y = x1 + lambda x2 the relative degree drops to 1 and u* has m (v - x2)/lambda."""
    s = fblin.load_model("cubic_msd")
    lam = sp.Symbol("lam", real=True)
    s2 = s.with_output(X1 + lam * X2)
    assert fblin.relative_degree(s2) == 1
    fb = fblin.linearizing_feedback(s2)
    m, kl, cl, kc = (_sym(n) for n in ("m", "k_l", "c_l", "k_c"))
    expected = kl * X1 + cl * X2 + kc * X1**3 + m * (fb.v[0] - X2) / lam
    assert sp.simplify(fb.u.expr - expected) == 0


def test_eq25_keep_linear_part_duffing():
    """Eq 25: keeping the linear mass-spring-damper dynamics gives u = k_q y^2 + k_c y^3 + v."""
    s = fblin.load_model("duffing")
    fb = fblin.linearizing_feedback(s, target="linear part")
    kq, kc = _sym("k_q"), _sym("k_c")
    assert sp.expand(fb.u.expr - (kq * X1**2 + kc * X1**3 + fb.v[0])) == 0
    # the closed loop keeps the linear part of eq 23: y'' = (-k_l y - c_l y' + v)/m
    m, kl, cl = _sym("m"), _sym("k_l"), _sym("c_l")
    xi1, xi2 = sp.symbols("xi1 xi2", real=True)
    assert sp.simplify(fb.closed_loop[0] - (-kl * xi1 - cl * xi2 + fb.v[0]) / m) == 0


def test_table1_linear_natural_frequency_from_linearize():
    """Table 1 caption: the underlying linear system has 3.56 Hz and 2.24 % damping (rounded)."""
    import numpy as np

    lin = fblin.linearize(fblin.load_model("duffing"), [0.0, 0.0])
    eig = np.linalg.eigvals(lin.A)
    wn = abs(eig[0])
    assert abs(wn / (2 * np.pi) - 3.56) < 0.005
    assert abs(-eig[0].real / wn - 0.0224) < 0.00005
