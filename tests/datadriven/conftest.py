"""Test-only estimators and a closed-loop runner for the data-driven controller tests.

``PlantCopy`` is the "perfect-state estimator": it runs its own copy of the plant (an
:class:`~fblin.ident.NLSSModel`) on the applied inputs, so it returns the true plant state when the
test's plant is that same model started at rest.  It follows the contract of
``fblin.estimation.UKF``: ``state = est.init()``, ``x_hat, state = est.step(state, y, u_applied)``
with ``u_applied`` the input held over the previous interval (ignored at the first step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from fblin.ident import NLSSModel


def plant_step(plant: NLSSModel, x: np.ndarray, u: float) -> np.ndarray:
    """One step of eq (10): x+ = A x + B u + E zeta(C x)."""
    return plant.A @ x + plant.B * u + plant.E @ plant.zeta(plant.C @ x)


@dataclass(frozen=True)
class PlantCopy:
    """Perfect-state estimator: x_hat(n) = plant state, obtained by simulating the plant on the applied u."""

    plant: NLSSModel

    def init(self) -> None:
        return None

    def step(self, state: np.ndarray | None, y: float, u_applied: float) -> tuple[np.ndarray, np.ndarray]:
        x = np.zeros(self.plant.nx) if state is None else plant_step(self.plant, state, u_applied)
        return x, x


@dataclass
class Loop:
    """A closed-loop run: y(n), u(n), the reference y_ref(n) at each instant, the controller states after each step."""

    y: np.ndarray
    u: np.ndarray
    y_ref: np.ndarray
    states: list


def run_loop(ctrl, plant: NLSSModel, v_out: np.ndarray, state=None) -> Loop:
    """Run ``ctrl`` on ``plant`` (from rest) for ``len(v_out)`` outer periods, v held over each."""
    N = ctrl.n_p_max
    state = ctrl.init() if state is None else state
    x = np.zeros(plant.nx)
    n_total = len(v_out) * N
    y, u, y_ref, states = np.empty(n_total), np.empty(n_total), np.zeros(n_total), []
    for n in range(n_total):
        y[n] = plant.C @ x
        if n:  # y_ref(n) = y_ref(i+1|k) of the step before (y_ref(0) = C x_ref(0|0) = 0)
            y_ref[n] = states[-1].y_ref[(n - 1) % N]
        u[n], state = ctrl.step(state, y[n], v_out[n // N])
        states.append(state)
        x = plant_step(plant, x, u[n])
    return Loop(y, u, y_ref, states)


def rel_rms(err: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(np.mean(err ** 2)) / np.sqrt(np.mean(ref ** 2)))


def random_model(rng: np.random.Generator, nx: int, s: int, *, ts: float = 1e-3, e_scale: float = 1.0) -> NLSSModel:
    """A random NLSS model with a stable linear part (spectral radius 0.3..0.95), E ~ e_scale N(0, 1)."""
    A = rng.standard_normal((nx, nx))
    A *= rng.uniform(0.3, 0.95) / np.max(np.abs(np.linalg.eigvals(A)))
    E = e_scale * rng.standard_normal((nx, s))
    return NLSSModel(A=A, B=rng.standard_normal(nx), C=rng.standard_normal(nx), E=E,
                     zeta_powers=tuple(range(2, 2 + s)), ts=ts)


@pytest.fixture
def b3() -> NLSSModel:
    return NLSSModel.floren_table_b3()
