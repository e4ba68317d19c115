"""The one place where fblin creates SymPy symbols from names.

States, inputs and parameters read from strings (model files, the Python API)
are real symbols, so that SymPy may simplify ``conjugate`` and ``Abs`` of real
quantities.  Symbols the user passes in are kept as they are.
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Iterable, Sequence

import sympy as sp

from ..exceptions import DimensionError

__all__ = ["make_symbol", "as_symbols", "TIME"]

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")

#: The time variable used for references and derivatives in ``t``.
TIME = sp.Symbol("t", real=True)


def make_symbol(name: str, *, where: str = "name") -> sp.Symbol:
    """Return the real SymPy symbol called ``name``.

    Raises
    ------
    DimensionError
        If ``name`` is not an identifier (letters, digits, ``_``; starting with
        a letter) or is a Python keyword.
    """
    if not isinstance(name, str) or not _NAME.match(name) or keyword.iskeyword(name):
        raise DimensionError(
            f"{where}: {name!r} is not a valid symbol name; use letters, digits and '_' "
            "starting with a letter (e.g. 'x1', 'theta_dot')"
        )
    return sp.Symbol(name, real=True)


def as_symbols(items: Iterable[object] | None, *, where: str) -> tuple[sp.Symbol, ...]:
    """Convert names or symbols to a tuple of distinct symbols.

    Raises
    ------
    DimensionError
        For an item that is neither a string nor a :class:`sympy.Symbol`, or
        for duplicates.
    """
    if items is None:
        return ()
    if isinstance(items, (str, sp.Symbol)):
        items = [items]
    out: list[sp.Symbol] = []
    for i, item in enumerate(items):
        if isinstance(item, sp.Symbol):
            out.append(item)
        elif isinstance(item, str):
            out.append(make_symbol(item, where=f"{where}[{i}]"))
        else:
            raise DimensionError(
                f"{where}[{i}]: expected a name or a sympy.Symbol, got {type(item).__name__} {item!r}"
            )
    names = [s.name for s in out]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise DimensionError(f"{where}: duplicate names {dupes}; each name must appear once")
    return tuple(out)


def symbol_names(symbols: Sequence[sp.Symbol]) -> list[str]:
    """Names of ``symbols`` in order."""
    return [s.name for s in symbols]
