"""Description expressions by a grammar: text to a sympy expression, never by evaluation.

A value such as ``"m2*lc2**2 + I2"`` or an angle such as ``"pi/2"`` is parsed by Python's ``ast``
(used as a tokenizer and parser only: nothing is compiled or run) and the tree is rebuilt node by
node from this whitelist::

    expr   := number | name | expr op expr | ("+" | "-") expr | "(" expr ")" | func "(" args ")"
    op     := "+" | "-" | "*" | "/" | "**"
    number := decimal literal, e.g. 2, 0.15, 1.5e-3 (no hex, underscores, complex)
    name   := a declared quantity, or the constant pi
    func   := sqrt(x) | sin(x) | cos(x) | tan(x) | atan2(y, x)

Anything else (attributes, calls of other names, subscripts, lambdas, comprehensions, strings,
comparisons, dunder names) is an :class:`ExpressionError` saying what was found. ``LIMITS`` bounds
the text (length, printable ASCII), the tree (operands and operations, nesting depth) and what the
derivation will do with the result: an exponent must be a number (no quantity in it) equal to an
integer in [-8, 8] or to +-1/2; the expression multiplied out has a bounded count of terms and a
bounded total degree (sympy merges ``(l**8)**8`` into ``l**64``); every subexpression, evaluated in
floating point at the quantities' values, stays finite and within ``max_magnitude``, and an exact
number within ``max_bits``. So a division by zero, the square root of a negative value or a tower
of powers is rejected before sympy builds anything large. Decimal literals are kept exact
(0.15 -> 3/20), as the numbers of a description are.
"""

from __future__ import annotations

import ast
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class Limits:
    max_length: int = 256  # characters; the longest shipped expression has 42
    max_nodes: int = 64  # operands and operations; the longest shipped expression has 19
    max_depth: int = 24  # nesting of the syntax tree
    max_exponent: int = 8  # |integer exponent|
    max_terms: int = 32  # terms of the expression multiplied out (the shipped ones have at most 5)
    max_degree: int = 16  # total degree in quantities, pi and function values (the shipped: 3)
    max_magnitude: float = 1e12  # |value| of every subexpression at the quantities' values
    max_bits: int = 128  # numerator and denominator of an exact number (about 38 digits)


LIMITS = Limits()

CONSTANTS: dict[str, tuple[sp.Expr, float]] = {"pi": (sp.pi, math.pi)}
# name: (arity, sympy function, float function)
FUNCTIONS: dict[str, tuple[int, Callable[..., sp.Expr], Callable[..., float]]] = {
    "sqrt": (1, sp.sqrt, math.sqrt),
    "sin": (1, sp.sin, math.sin),
    "cos": (1, sp.cos, math.cos),
    "tan": (1, sp.tan, math.tan),
    "atan2": (2, sp.atan2, math.atan2),
}
GRAMMAR = "numbers, quantity names, pi, + - * / **, parentheses, sqrt sin cos tan atan2"
_DECIMAL = re.compile(r"(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_HALF = (sp.Rational(1, 2), sp.Rational(-1, 2))
# What a rejected node is, in the words of the message.
_FOUND = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscripts",
    ast.Lambda: "lambdas",
    ast.ListComp: "comprehensions",
    ast.SetComp: "comprehensions",
    ast.DictComp: "comprehensions",
    ast.GeneratorExp: "comprehensions",
    ast.Compare: "comparisons",
    ast.BoolOp: "and/or",
    ast.IfExp: "if-else",
    ast.NamedExpr: "assignments",
    ast.Starred: "starred arguments",
    ast.JoinedStr: "strings",
    ast.List: "lists",
    ast.Tuple: "tuples",
    ast.Dict: "dicts",
    ast.Set: "sets",
}


class ExpressionError(ValueError):
    """An expression outside the grammar or its limits; the message says what and where."""


class UnknownQuantity(ExpressionError):
    """A well-formed name that is not a declared quantity."""


@dataclass(frozen=True)
class _Value:
    """A parsed subexpression: its sympy form, its float value at the quantities' values, the count
    of its terms multiplied out and its total degree in the non-rational atoms."""

    expr: sp.Expr
    number: float
    terms: int = 1
    degree: int = 0


def parse_expression(text: str, quantities: Mapping[sp.Symbol, sp.Expr], limits: Limits = LIMITS) -> sp.Expr:
    """``text`` as a sympy expression over the symbols in ``quantities`` (symbol: its value).

    Raise :class:`ExpressionError` for anything outside the grammar or the limits."""
    if not isinstance(text, str):
        raise ExpressionError("expected a string")
    if len(text) > limits.max_length:
        raise ExpressionError(f"longer than {limits.max_length} characters")
    bad = next((c for c in text if not " " <= c <= "~"), None)
    if bad is not None:
        raise ExpressionError(f"character {bad!r} is not allowed (printable ASCII only)")
    text = text.strip()
    if not text:
        raise ExpressionError("empty")
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        where = f" at column {exc.offset}" if exc.offset and 0 < exc.offset <= len(text) else ""
        detail = f" ({exc.msg})" if exc.msg and exc.msg != "invalid syntax" else ""
        raise ExpressionError(f"invalid syntax{where}{detail}") from None
    except (RecursionError, MemoryError, ValueError):  # the parser's own nesting limits
        raise ExpressionError("too deeply nested") from None
    nodes = sum(isinstance(n, ast.expr) for n in ast.walk(tree))
    if nodes > limits.max_nodes:
        raise ExpressionError(f"{nodes} operands and operations, more than {limits.max_nodes}")
    return _Builder(text, quantities, limits).build(tree.body, 1).expr


class _Builder:
    def __init__(self, text: str, quantities: Mapping[sp.Symbol, sp.Expr], limits: Limits):
        self.text = text
        self.symbols = {s.name: s for s in quantities}
        self.floats = {s.name: float(v) for s, v in quantities.items()}
        self.limits = limits

    def build(self, node: ast.expr, depth: int) -> _Value:
        if depth > self.limits.max_depth:
            raise ExpressionError(f"nested deeper than {self.limits.max_depth}")
        if isinstance(node, ast.Constant):
            value = self.constant(node)
        elif isinstance(node, ast.Name):
            value = self.name(node.id)
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            inner = self.build(node.operand, depth + 1)
            sign = -1 if isinstance(node.op, ast.USub) else 1
            value = _Value(sign * inner.expr, sign * inner.number, inner.terms, inner.degree)
        elif isinstance(node, ast.BinOp):
            try:
                value = self.binary(node, depth)
            except OverflowError:  # a float power out of range
                raise ExpressionError(
                    f"{self.source(node)} is beyond +-{self.limits.max_magnitude:g}"
                ) from None
        elif isinstance(node, ast.Call):
            value = self.call(node, depth)
        else:
            found = _FOUND.get(type(node), f"'{self.source(node)}'")
            raise ExpressionError(f"{found} not allowed (allowed: {GRAMMAR})")
        return self.checked(value, node)

    def constant(self, node: ast.Constant) -> _Value:
        if isinstance(node.value, str):
            raise ExpressionError(f"strings not allowed (allowed: {GRAMMAR})")
        source = ast.get_source_segment(self.text, node) or ""
        if type(node.value) not in (int, float) or not _DECIMAL.fullmatch(source):
            raise ExpressionError(f"{source or node.value!r} is not a decimal number")
        exact = sp.Integer(int(source)) if type(node.value) is int else sp.Rational(source)
        return _Value(exact, float(source))

    def name(self, name: str) -> _Value:
        if name in self.symbols:
            return _Value(self.symbols[name], self.floats[name], 1, 1)
        if name in CONSTANTS:
            return _Value(*CONSTANTS[name], 1, 1)
        if name in FUNCTIONS:
            raise ExpressionError(f"{name} is a function: write {name}(...)")
        if not _NAME.fullmatch(name):
            raise ExpressionError(f"{name!r} is not a quantity name (names match {_NAME.pattern})")
        raise UnknownQuantity(f"unknown quantity {name}")

    def binary(self, node: ast.BinOp, depth: int) -> _Value:
        a = self.build(node.left, depth + 1)
        b = self.build(node.right, depth + 1)
        op = node.op
        if isinstance(op, ast.Pow):
            return self.power(a, b, node)
        if isinstance(op, (ast.Add, ast.Sub)):
            sign = 1 if isinstance(op, ast.Add) else -1
            degree = max(a.degree, b.degree)
            return _Value(a.expr + sign * b.expr, a.number + sign * b.number, a.terms + b.terms, degree)
        if isinstance(op, ast.Mult):
            return _Value(a.expr * b.expr, a.number * b.number, a.terms * b.terms, a.degree + b.degree)
        if isinstance(op, ast.Div):
            if b.number == 0 or b.expr.is_zero:
                raise ExpressionError(f"division by zero ({self.source(node.right)} is 0)")
            return _Value(a.expr / b.expr, a.number / b.number, a.terms * b.terms, a.degree + b.degree)
        raise ExpressionError(f"operator {type(op).__name__} not allowed (allowed: {GRAMMAR})")

    def power(self, base: _Value, exponent: _Value, node: ast.BinOp) -> _Value:
        k = exponent.expr
        small_integer = k.is_Integer and abs(int(k)) <= self.limits.max_exponent
        if k.free_symbols or not (small_integer or k in _HALF):
            raise ExpressionError(
                f"exponent {self.source(node.right)} not allowed (integers from -{self.limits.max_exponent} "
                f"to {self.limits.max_exponent}, or 1/2)"
            )
        if base.number == 0 and k.is_negative:
            raise ExpressionError(f"division by zero ({self.source(node.left)} is 0)")
        if base.number < 0 and not k.is_Integer:
            raise ExpressionError(f"square root of a negative value ({self.source(node.left)})")
        n = abs(int(k)) if k.is_Integer else 1
        # A sum of t terms to the power n has comb(t + n - 1, n) terms multiplied out.
        terms = math.comb(base.terms + n - 1, n)
        return _Value(base.expr**k, base.number ** float(k), terms, base.degree * n)

    def call(self, node: ast.Call, depth: int) -> _Value:
        func = node.func.id if isinstance(node.func, ast.Name) else None
        if func not in FUNCTIONS:
            shown = self.source(node.func)
            raise ExpressionError(f"calls of {shown!r} not allowed (functions: {', '.join(FUNCTIONS)})")
        arity, symbolic, numeric = FUNCTIONS[func]
        if node.keywords or len(node.args) != arity:
            raise ExpressionError(f"{func} takes {arity} argument{'s' if arity > 1 else ''}")
        args = [self.build(a, depth + 1) for a in node.args]
        if func == "sqrt" and args[0].number < 0:
            raise ExpressionError(f"square root of a negative value ({self.source(node.args[0])})")
        expr = symbolic(*(a.expr for a in args))
        return _Value(expr, numeric(*(a.number for a in args)), 1, 0 if expr.is_Rational else 1)

    def source(self, node: ast.expr) -> str:
        """The text of a subexpression as written (cut to 40 characters)."""
        return (ast.get_source_segment(self.text, node) or ast.unparse(node))[:40]

    def checked(self, value: _Value, node: ast.expr) -> _Value:
        limits = self.limits
        shown = self.source(node)
        if not math.isfinite(value.number) or abs(value.number) > limits.max_magnitude:
            raise ExpressionError(
                f"{shown} evaluates to {value.number:.3g}, beyond +-{limits.max_magnitude:g}"
            )
        if value.degree > limits.max_degree:
            raise ExpressionError(f"{shown} has degree {value.degree}, more than {limits.max_degree}")
        if value.terms > limits.max_terms:
            raise ExpressionError(
                f"{shown} has {value.terms} terms multiplied out, more than {limits.max_terms}"
            )
        if value.expr.has(sp.zoo, sp.oo, sp.nan, sp.I):
            raise ExpressionError(f"{shown} is not a finite real number")
        e = value.expr
        # Exact numbers: repeated powers of a long decimal would otherwise grow without bound.
        if e.is_Rational and max(e.p.bit_length(), e.q.bit_length()) > limits.max_bits:
            raise ExpressionError(f"{shown} has more than {limits.max_bits} bits as an exact fraction")
        return value
