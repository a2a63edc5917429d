"""Printing straight-line C from sympy: the C99 printer with fixed array names, operation counts as
the printer writes them, the trigonometric normal form, and declaration wrapping.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE


# --- sympy -> C ------------------------------------------------------------------------------
class KernelPrinter(C99CodePrinter):
    """C99 with a fixed symbol -> C name map; small integer powers as products (pow() costs a
    library call where two multiplications do)."""

    def __init__(self, names: dict[sp.Symbol, str]):
        super().__init__()
        self.names = names

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        try:
            return self.names[expr]
        except KeyError:
            raise ValueError(f"symbol {expr} has no C name in this kernel") from None

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exp = expr.args
        if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
            b = self.parenthesize(base, PRECEDENCE["Mul"])
            product = "*".join([b] * abs(int(exp)))
            return product if exp > 0 else f"1.0/({product})"
        return super()._print_Pow(expr)


def count_ops(exprs: list[sp.Expr]) -> dict[str, int]:
    """Operations of straight-line code as the printer writes it: ``add`` (and subtract),
    ``mul``, ``div``, ``neg`` and one entry per library function (``sqrt``, ``pow``, ...).
    Rational constants are folded by the compiler and cost nothing."""
    tally: dict[str, int] = {}

    def bump(key: str, k: int = 1) -> None:
        if k > 0:
            tally[key] = tally.get(key, 0) + k

    def walk(e: sp.Basic, in_add: bool = False) -> None:
        # a negative term of a sum is printed as a subtraction, elsewhere as a unary minus
        if e.is_Atom:
            return
        if e.is_Add:
            bump("add", len(e.args) - 1)
        elif e.is_Mul:
            coeff, factors = e.as_coeff_mul()
            num = [f for f in factors if not (f.is_Pow and f.exp.is_negative)]
            den = [f for f in factors if f.is_Pow and f.exp.is_negative]
            if coeff.is_negative and not in_add:
                bump("neg")
            bump("mul", len(num) + (abs(coeff) != 1) - 1)
            if den:
                bump("div")
                bump("mul", len(den) - 1)
                for f in den:
                    walk(sp.Pow(f.base, -f.exp))
                for f in num:
                    walk(f)
                return
        elif e.is_Pow:
            exp = e.exp
            if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
                bump("mul", abs(int(exp)) - 1)
                bump("div", 1 if exp < 0 else 0)
            elif exp == -1:
                bump("div")
            else:
                bump("sqrt" if exp == sp.Rational(1, 2) else "pow")
        elif isinstance(e, sp.Function):
            bump(type(e).__name__.lower())
        for arg in e.args:
            walk(arg, e.is_Add)

    for e in exprs:
        walk(e)
    return tally


def ops_summary(ops: dict[str, int]) -> str:
    keys = sorted(ops, key=lambda k: (-ops[k], k))
    return ", ".join(f"{ops[k]} {k}" for k in keys) if keys else "no arithmetic"


def trig_normal_form(
    e: sp.Expr, sin: list[sp.Symbol], cos: list[sp.Symbol], collect: list[sp.Symbol]
) -> sp.Expr:
    """The polynomial ``e`` in s_i = sin(q_i), c_i = cos(q_i) reduced modulo s_i^2 + c_i^2 = 1 (every
    s_i to degree <= 1), then collected in ``collect``. A normal form, not a search: linear in the
    number of expanded terms."""
    e = sp.expand(e)
    if e == 0 or not (e.free_symbols & set(sin)):
        return sp.collect(e, collect) if e != 0 else e
    gens = sorted(e.free_symbols, key=str)
    terms = []
    for monomial, coeff in sp.Poly(e, *gens).terms():
        t = coeff
        for g, k in zip(gens, monomial):
            if k >= 2 and g in sin:
                t *= g ** (k % 2) * (1 - cos[sin.index(g)] ** 2) ** (k // 2)
            else:
                t *= g**k
        terms.append(t)
    return sp.collect(sp.expand(sp.Add(*terms)), collect)


def wrap_declaration(head: str, params: list[str], width: int = 100) -> str:
    """``head(p1, p2, ...)``, wrapped after a comma and aligned when longer than ``width``."""
    lines, line = [], head + "("
    for i, par in enumerate(params):
        piece = par + (", " if i < len(params) - 1 else ")")
        if len(line) + len(piece.rstrip()) > width and i > 0:
            lines.append(line.rstrip())
            line = " " * (len(head) + 1)
        line += piece
    lines.append(line)
    return "\n".join(lines)


def c_double(x: float) -> str:
    r = repr(float(x))
    return r if any(ch in r for ch in ".eEn") else r + ".0"


class CCode(str):
    """Text the emitter wrote itself (statements, declarations, numbers, its own comments): it goes
    into the C as it is. Every other string of a template's context is escaped (``c_text``)."""


_CONTROL = {chr(c): "?" for c in range(32)} | {"\x7f": "?"}


def c_text(s: str) -> str:
    """``s`` made safe inside a C comment and a C string literal alike (and on one line of a
    Makefile or Markdown): no comment delimiter, no quote or backslash that ends or escapes a
    string, no line break or control character; non-ASCII becomes '?'."""
    out = s.replace("\\", "\\\\").replace('"', '\\"').replace("*/", "* /").replace("/*", "/ *")
    out = out.replace("\n", "\\n").replace("\r", "\\r").replace("\t", " ")
    out = "".join(_CONTROL.get(ch, ch) if ord(ch) < 128 else "?" for ch in out)
    return out
