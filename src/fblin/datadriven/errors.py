"""Errors and warnings of :mod:`fblin.datadriven`."""

from __future__ import annotations

from ..exceptions import FblinError

__all__ = ["ControllerDesignError", "ResampledModelWarning"]


class ControllerDesignError(FblinError, ValueError):
    """The predictive linearising controller cannot be designed with these settings.

    Raised for a non-integer rate ratio :math:`t_{out}/t_{in}`, non-positive weights
    :math:`Q, R_\\Delta`, a minimum horizon out of range, or a model whose linear part is
    unstable (the reference model of Floren et al. eq 11 would diverge).
    """


class ResampledModelWarning(UserWarning):
    """The model's sample time differs from the inner-loop period; the controller re-discretised it.

    The model actually used is ``ctrl.model`` (see :meth:`fblin.ident.NLSSModel.resample`).
    """
