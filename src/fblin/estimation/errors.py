"""Errors of :mod:`fblin.estimation`."""

from __future__ import annotations

from ..exceptions import FblinError

__all__ = ["EstimationError"]


class EstimationError(FblinError, ValueError):
    """A filter step cannot be carried out: a non-finite measurement or input, or a diverged covariance.

    The message names the time step :math:`k` at which it happened.
    """
