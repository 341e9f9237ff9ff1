"""Expressions written in a system file (``pi/2``, ``-160*deg``, a surface's Phi): parsed by a small
whitelisted AST walker into SymPy, never with ``eval``, their constants bounded."""
from __future__ import annotations

import ast
import math
from typing import Iterable

import sympy as sp

from .. import schema as _schema
from .text import _clip


# ----------------------------------------------------------------------------- expressions

_FUNCTIONS = {"sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos,
              "atan": sp.atan, "atan2": sp.atan2, "sqrt": sp.sqrt, "exp": sp.exp, "log": sp.log,
              "abs": sp.Abs, "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh}
_CONSTANTS = {"pi": sp.pi, "e": sp.E, "deg": sp.pi / 180}
_MAX_LOG10 = 400  # constant parts of an expression stay within 1e-400 .. 1e400 in magnitude


def _log10_abs(x: sp.Expr) -> float | None:
    """log10 |x| of a constant, cheaply (from bit lengths and binary exponents where it
    can); None for zero, non-constants and values without a magnitude (nan, zoo)."""
    if not x.is_number:
        return None
    if x.is_Rational:
        p, q = abs(int(x.p)), int(x.q)
        return None if p == 0 else (p.bit_length() - q.bit_length()) * math.log10(2)
    if x.is_Float:
        _sign, man, exp, bc = x._mpf_
        return None if not man or not isinstance(exp, int) else (exp + bc) * math.log10(2)
    v = sp.Abs(x.evalf(15))  # bounded: every part of x was checked when it was built
    return _log10_abs(v) if v.is_Float or v.is_Rational else None


def _bounded(v: sp.Expr, node: ast.AST) -> sp.Expr:
    """Refuse a constant sub-expression beyond 1e400 (or below 1e-400) in magnitude."""
    m = _log10_abs(v) if v.is_number else None
    if m is not None and abs(m) > _MAX_LOG10:
        raise ValueError(f"'{_clip(ast.unparse(node), 40)}' is about 1e{m:.0f} in magnitude "
                         f"(constants in 1e-{_MAX_LOG10} .. 1e{_MAX_LOG10})")
    return v


def _power(a: sp.Expr, b: sp.Expr) -> sp.Expr:
    """a ** b, refusing constant exponents that SymPy would expand for ever (9**9**9) and
    constant powers whose magnitude, estimated from log10 |a| before computing, is beyond
    1e400 (((9**64)**64)**64 has 250 000 digits)."""
    if b.is_number:
        try:
            fb = float(b)
        except TypeError:  # a complex exponent
            raise ValueError(f"exponent {_clip(str(b), 30)} is not real") from None
        if abs(fb) > 64:
            raise ValueError(f"exponent {b} is too large (|exponent| <= 64)")
        m = _log10_abs(a) if a.is_number else None
        if m is not None and abs(fb * m) > _MAX_LOG10:
            raise ValueError(f"a power of about 1e{fb * m:.0f} is out of range "
                             f"(constants in 1e-{_MAX_LOG10} .. 1e{_MAX_LOG10})")
    return a ** b


_GROWING = ("exp", "sinh", "cosh")  # overflow 1e400 beyond |x| ~ 921

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
           ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b, ast.Pow: _power}


def parse_expression(text: str, symbols: Iterable[str] = ()) -> sp.Expr:
    """Parse an arithmetic expression into SymPy without ``eval``.

    Parameters
    ----------
    text : str
        Expression over numbers, ``+ - * / **``, the functions ``sin cos tan asin acos atan
        atan2 sqrt exp log abs sinh cosh tanh``, the constants ``pi``, ``e`` and ``deg``
        (pi/180), and the names in `symbols`.
    symbols : iterable of str
        Free variables the expression may use (for instance ``x``, ``y``, ``t``).

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ValueError
        On any other syntax or name.
    """
    names = {s: sp.Symbol(s, real=True) for s in symbols}

    def walk(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
                and not isinstance(node.value, bool):
            return sp.nsimplify(node.value) if isinstance(node.value, int) else sp.Float(node.value)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = walk(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _bounded(_BINOPS[type(node.op)](walk(node.left), walk(node.right)), node)
        if isinstance(node, ast.Name):
            if node.id in names:
                return names[node.id]
            if node.id in _CONSTANTS:
                return _CONSTANTS[node.id]
            raise ValueError(f"unknown name '{node.id}'")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in _FUNCTIONS and not node.keywords:
            args = [walk(a) for a in node.args]
            if node.func.id in _GROWING and len(args) == 1 and args[0].is_number:
                m = _log10_abs(args[0])
                if m is not None and m > 3:  # |x| > 1000
                    raise ValueError(f"'{_clip(ast.unparse(node), 40)}' is out of range "
                                     f"(constants in 1e-{_MAX_LOG10} .. 1e{_MAX_LOG10})")
            try:
                return _bounded(_FUNCTIONS[node.func.id](*args), node)
            except TypeError as exc:  # wrong number of arguments
                raise ValueError(f"'{_clip(ast.unparse(node), 40)}': {exc}") from None
        raise ValueError(f"'{ast.unparse(node)}' is not allowed in an expression")

    if len(text) > _schema.MAX_EXPRESSION:
        raise ValueError(f"an expression of {len(text)} characters is too long "
                         f"({_schema.MAX_EXPRESSION} at most)")
    try:
        return walk(ast.parse(text.strip(), mode="eval"))
    except SyntaxError as exc:
        raise ValueError(f"'{text}' is not an expression ({exc.msg})") from None
    except (RecursionError, MemoryError):
        raise ValueError(f"'{text[:40]}...' is nested too deeply") from None
