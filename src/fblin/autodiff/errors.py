"""Errors of the algorithmic-differentiation subpackage :mod:`fblin.autodiff`.

Both subclass :class:`fblin.FblinError` and the matching built-in exception.
"""

from __future__ import annotations

from ..exceptions import FblinError

__all__ = ["UnsupportedFunctionError", "CompilerError"]


class UnsupportedFunctionError(FblinError, NotImplementedError):
    """An expression uses a function that Taylor arithmetic (or the C printer) does not support.

    Taylor propagation needs functions that are analytic where they are
    evaluated; non-smooth ones (``Abs``, ``sign``, ``Piecewise``, ``Heaviside``,
    ``Min``/``Max``) and unknown functions are refused with this error.
    """


class CompilerError(FblinError, RuntimeError):
    """No C compiler was found, or compiling generated C code failed."""
