"""Numeric plant evaluation shared by the experiments and the controllers of :mod:`fblin.digital`."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..exceptions import SimulationError
from ..systems.affine import AffineSystem

__all__ = ["held_step", "plant_rhs"]


def plant_rhs(system: AffineSystem) -> Callable[[np.ndarray, float], np.ndarray]:
    r"""The numeric right-hand side :math:`(x, u) \mapsto f(x) + g(x)u` of a SISO system."""
    fn = system.function(system.rhs(), extra=[system.inputs])
    return lambda x, u: np.asarray(fn(x, u), dtype=float).reshape(-1)


def held_step(rhs: Callable[[np.ndarray, float], np.ndarray], x: Any, u: float, delta: float, *,
              t0: float = 0.0, rtol: float = 1e-12, atol: float = 1e-14) -> np.ndarray:
    r"""Integrate :math:`\dot x = f(x) + g(x)u` over one sample with ``u`` held (DOP853).

    Raises
    ------
    SimulationError
        If :func:`scipy.integrate.solve_ivp` fails, with its message.
    """
    from scipy.integrate import solve_ivp  # lazy: keeps `import fblin` fast

    sol = solve_ivp(lambda t, xx: rhs(xx, u), (t0, t0 + delta), np.asarray(x, dtype=float), method="DOP853",
                    rtol=rtol, atol=atol)
    if not sol.success:
        raise SimulationError(f"held_step: integration over [{t0}, {t0 + delta}] failed: {sol.message}")
    return sol.y[:, -1]
