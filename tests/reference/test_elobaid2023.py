"""Reference: Elobaid (2023), "Introduction to feedback linearization under digital control".

The prelude system (slides "Prelude" to "Now we can apply input-output feedback
linearization"): r = 2, z = phi(x) = (2 x1 + cos x1, x2 - sin x1),
dz2/dt = -z1 - z2 + z1 z2 + u and u = z1 + z2 - z1 z2 + v.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

import fblin

X1, X2 = sp.symbols("x1 x2", real=True)
XI1, XI2 = sp.symbols("xi1 xi2", real=True)


def _system() -> fblin.AffineSystem:
    return fblin.load_model("elobaid_prelude")


def test_relative_degree_is_two():
    """Slides: 'ydd ... a function of the control u  =>  r = 2'."""
    assert fblin.relative_degree(_system()) == 2


def test_coordinates_phi():
    """Slides: z = phi(x) = (2 x1 + cos x1, x2 - sin x1), D phi = [[2 - sin x1, 0], [-cos x1, 1]]."""
    nf = fblin.normal_form(_system())
    assert sp.simplify(nf.xi[0] - (2 * X1 + sp.cos(X1))) == 0
    assert sp.simplify(nf.xi[1] - (X2 - sp.sin(X1))) == 0
    expected = sp.Matrix([[2 - sp.sin(X1), 0], [-sp.cos(X1), 1]])
    assert sp.simplify(sp.Matrix(nf.jacobian.expr) - expected) == sp.zeros(2, 2)


def test_dynamics_in_z_coordinates():
    """Slides: dz1/dt = z2, dz2/dt = -z1 - z2 + z1 z2 + u (exact equality after expansion)."""
    nf = fblin.normal_form(_system())
    u = _system().inputs[0]
    assert nf.dynamics[0] == XI2
    assert sp.expand(nf.dynamics[1] - (-XI1 - XI2 + XI1 * XI2 + u)) == 0
    assert sp.expand(nf.alpha_z - (-XI1 - XI2 + XI1 * XI2)) == 0
    assert nf.beta_z == 1


def test_linearizing_feedback():
    """Slides: u = z1 + z2 - z1 z2 + v, written in x through z = phi(x)."""
    fb = fblin.linearizing_feedback(_system())
    v = fb.v[0]
    z1, z2 = 2 * X1 + sp.cos(X1), X2 - sp.sin(X1)
    expected = z1 + z2 - z1 * z2 + v
    assert fblin.symbolic.generic.is_identically_zero(fb.u.expr - expected)


def test_inverse_not_in_closed_form_but_reported():
    """z1 = 2 x1 + cos x1 has no closed-form inverse: the normal form says so (inverse is None)."""
    nf = fblin.normal_form(_system())
    assert nf.inverse is None
    assert nf.dynamics is not None  # rewritten in z nonetheless


def test_numeric_feedback_matches_formula(rng):
    """The vectorised feedback equals the slide formula at random states (tolerance 1e-12, rounding only)."""
    fb = fblin.linearizing_feedback(_system())
    x = rng.uniform(-2, 2, size=(50, 2))
    v = rng.uniform(-1, 1, size=50)
    z1 = 2 * x[:, 0] + np.cos(x[:, 0])
    z2 = x[:, 1] - np.sin(x[:, 0])
    np.testing.assert_allclose(fb(x, v), z1 + z2 - z1 * z2 + v, rtol=1e-12, atol=1e-12)
