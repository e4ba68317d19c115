"""Safe parsing of expressions written by users (model files, strings in the API).

Nothing here calls :func:`eval`, :func:`exec` or :func:`sympy.sympify`: the text
is parsed by :func:`ast.parse` into a syntax tree, every node is checked against
an allow-list, and the SymPy expression is built node by node.  Allowed are

* numbers (integers and floats), the constants ``pi`` and ``E``;
* names declared by the caller (states, inputs, parameters);
* ``+ - * / **`` and unary ``+ -``;
* calls of ``sin cos tan exp log sqrt abs sign tanh atan atan2 Piecewise
  Heaviside Min Max`` (positional arguments only);
* inside ``Piecewise((value, condition), ...)`` only: tuples, comparisons
  ``< <= > >=`` and the constant ``True``.

Anything else -- attribute access, subscripts, lambda, strings, keywords,
dunder names, unknown calls -- raises :class:`~fblin.exceptions.UnsafeExpressionError`
naming where the text came from and the offending token.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping

import sympy as sp

from ..exceptions import UnsafeExpressionError

__all__ = ["parse_expression", "ALLOWED_FUNCTIONS"]

_MAX_LENGTH = 20_000
_MAX_POWER = 1_000
_MAX_BITS = 100_000

#: function name -> (SymPy constructor, allowed numbers of arguments)
ALLOWED_FUNCTIONS: dict[str, tuple[Callable[..., sp.Expr], tuple[int, ...]]] = {
    "sin": (sp.sin, (1,)),
    "cos": (sp.cos, (1,)),
    "tan": (sp.tan, (1,)),
    "exp": (sp.exp, (1,)),
    "log": (sp.log, (1,)),
    "sqrt": (sp.sqrt, (1,)),
    "abs": (sp.Abs, (1,)),
    "sign": (sp.sign, (1,)),
    "tanh": (sp.tanh, (1,)),
    "atan": (sp.atan, (1,)),
    "atan2": (sp.atan2, (2,)),
    "Heaviside": (sp.Heaviside, (1, 2)),
    "Min": (sp.Min, tuple(range(2, 33))),
    "Max": (sp.Max, tuple(range(2, 33))),
}
_CONSTANTS: dict[str, sp.Expr] = {"pi": sp.pi, "E": sp.E}
_BINOPS: dict[type, Callable[[sp.Expr, sp.Expr], sp.Expr]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
_COMPARE: dict[type, Callable[[sp.Expr, sp.Expr], sp.Basic]] = {
    ast.Lt: sp.Lt,
    ast.LtE: sp.Le,
    ast.Gt: sp.Gt,
    ast.GtE: sp.Ge,
}
_OPERATOR_HINTS = {
    ast.BitXor: "'^' is bitwise xor in Python syntax; write powers as '**'",
    ast.FloorDiv: "'//' is not allowed; write '/'",
    ast.Mod: "'%' is not allowed",
    ast.MatMult: "'@' is not allowed",
}


def _too_big(base: sp.Expr, exponent: sp.Expr) -> bool:
    """Whether ``base**exponent`` of two numbers would have more than ~10^5 bits."""
    try:
        b = abs(complex(base))
        if b <= 2.0:
            return False
        return math.log2(b) * abs(complex(exponent)) > _MAX_BITS
    except (OverflowError, ValueError):
        return True


class _Builder:
    def __init__(self, symbols: Mapping[str, sp.Symbol], where: str, text: str) -> None:
        self.symbols = symbols
        self.where = where
        self.text = text

    def fail(self, node: ast.AST | None, what: str) -> UnsafeExpressionError:
        token = ast.get_source_segment(self.text, node) if node is not None else None
        at = f" at {token!r}" if token else ""
        return UnsafeExpressionError(f"{self.where}: {what}{at} (in {self.text!r})")

    def build(self, node: ast.AST, *, in_piecewise: bool = False) -> sp.Basic:
        if isinstance(node, ast.Expression):
            return self.build(node.body)
        if isinstance(node, ast.Constant):
            value = node.value
            if value is True and in_piecewise:
                return sp.true
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise self.fail(node, f"constant {value!r} is not a number")
            return sp.Integer(value) if isinstance(value, int) else sp.Float(value)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self.build(node.operand)
            if isinstance(node.op, ast.UAdd):
                return self.build(node.operand)
            raise self.fail(node, f"operator {type(node.op).__name__} is not allowed")
        if isinstance(node, ast.BinOp):
            op = type(node.op)
            if op not in _BINOPS:
                hint = _OPERATOR_HINTS.get(op, f"operator {op.__name__} is not allowed")
                raise self.fail(node, hint)
            left = self.build(node.left)
            right = self.build(node.right)
            if op is ast.Pow and right.is_number and abs(complex(right)) > _MAX_POWER:
                raise self.fail(node, f"exponent larger than {_MAX_POWER} is not allowed")
            if op is ast.Pow and left.is_number and right.is_number and _too_big(left, right):
                raise self.fail(node, f"number {ast.get_source_segment(self.text, node)} is too large")
            return _BINOPS[op](left, right)
        if isinstance(node, ast.Call):
            return self.call(node)
        if isinstance(node, ast.Compare) and in_piecewise:
            if len(node.ops) != 1 or type(node.ops[0]) not in _COMPARE:
                raise self.fail(node, "only single comparisons < <= > >= are allowed")
            return _COMPARE[type(node.ops[0])](self.build(node.left), self.build(node.comparators[0]))
        if isinstance(node, ast.Attribute):
            raise self.fail(node, "attribute access is not allowed")
        if isinstance(node, ast.Lambda):
            raise self.fail(node, "lambda is not allowed")
        if isinstance(node, ast.Subscript):
            raise self.fail(node, "subscripts are not allowed")
        raise self.fail(node, f"{type(node).__name__} is not allowed")

    def name(self, node: ast.Name) -> sp.Basic:
        ident = node.id
        if ident.startswith("__"):
            raise self.fail(node, f"dunder name {ident!r} is not allowed")
        if ident in self.symbols:
            return self.symbols[ident]
        if ident in _CONSTANTS:
            return _CONSTANTS[ident]
        if ident in ALLOWED_FUNCTIONS or ident == "Piecewise":
            raise self.fail(node, f"function {ident!r} must be called with arguments")
        known = ", ".join(sorted(self.symbols)) or "none"
        raise self.fail(node, f"unknown name {ident!r}; declared symbols are: {known}")

    def call(self, node: ast.Call) -> sp.Basic:
        if not isinstance(node.func, ast.Name):
            raise self.fail(node.func, "only calls of allowed function names are allowed")
        fname = node.func.id
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(node, f"{fname}(): keyword or starred arguments are not allowed")
        if fname == "Piecewise":
            return self.piecewise(node)
        if fname not in ALLOWED_FUNCTIONS:
            allowed = ", ".join(sorted([*ALLOWED_FUNCTIONS, "Piecewise"]))
            raise self.fail(node.func, f"call of unknown function {fname!r}; allowed: {allowed}")
        func, arities = ALLOWED_FUNCTIONS[fname]
        if len(node.args) not in arities:
            raise self.fail(node, f"{fname}() takes {arities[0]} argument(s), got {len(node.args)}")
        return func(*[self.build(a) for a in node.args])

    def piecewise(self, node: ast.Call) -> sp.Basic:
        if not node.args:
            raise self.fail(node, "Piecewise() needs (value, condition) pairs")
        pieces = []
        for arg in node.args:
            if not isinstance(arg, ast.Tuple) or len(arg.elts) != 2:
                raise self.fail(arg, "each Piecewise argument must be a pair (value, condition)")
            value = self.build(arg.elts[0])
            cond = self.build(arg.elts[1], in_piecewise=True)
            pieces.append((value, cond))
        return sp.Piecewise(*pieces)


def parse_expression(text: str | int | float, symbols: Mapping[str, sp.Symbol], *, where: str) -> sp.Expr:
    """Parse ``text`` into a SymPy expression over the declared ``symbols``.

    Parameters
    ----------
    text : str or number
        The expression, e.g. ``"(-k*x1 - kc*x1**3 + u)/m"``.
    symbols : mapping of str to sympy.Symbol
        Every name the expression may use.
    where : str
        Where the text comes from (file and key), used in error messages.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    UnsafeExpressionError
        For syntax errors and for anything outside the allow-list.

    Examples
    --------
    >>> import sympy as sp
    >>> x = sp.Symbol("x", real=True)
    >>> parse_expression("2*x + cos(x)", {"x": x}, where="h[0]")
    2*x + cos(x)
    """
    if isinstance(text, bool):
        raise UnsafeExpressionError(f"{where}: expected an expression or a number, got {text!r}")
    if isinstance(text, (int, float)):
        return sp.Integer(text) if isinstance(text, int) else sp.Float(text)
    if not isinstance(text, str):
        raise UnsafeExpressionError(
            f"{where}: expected an expression string or a number, got {type(text).__name__}"
        )
    if len(text) > _MAX_LENGTH:
        raise UnsafeExpressionError(f"{where}: expression longer than {_MAX_LENGTH} characters")
    if not text.strip():
        raise UnsafeExpressionError(f"{where}: empty expression")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise UnsafeExpressionError(f"{where}: syntax error in {text!r}: {exc.msg}") from None
    builder = _Builder(symbols, where, text.strip())
    result = builder.build(tree)
    if not isinstance(result, sp.Expr):
        raise UnsafeExpressionError(f"{where}: {text!r} is not an arithmetic expression")
    return result
