"""Errors of :mod:`fblin.digital`."""

from __future__ import annotations

from ..exceptions import FblinError

__all__ = ["SampledDesignError"]


class SampledDesignError(FblinError, ValueError):
    """A sampled-data design was asked for with an invalid sample time, pole or setting.

    Raised for a sample time :math:`\\delta \\le 0` (or not finite) and for
    discrete-time poles on or outside the unit circle.
    """
