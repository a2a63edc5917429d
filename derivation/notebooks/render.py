"""Presentation helpers for the notebooks: exact rewrites of the pipeline's sympy objects into a
short, readable form, and LaTeX display.

Nothing here derives anything. :func:`tidy` only rewrites an expression into an equal one (it checks
the equality numerically before returning), choosing among a few trigonometric normal forms the
shortest; :func:`math` renders with the paper's abbreviations c_2 = cos q_2, s_23 = sin(q_2 + q_3).
The pipeline itself never simplifies (it does not need to: CasADi's CSE handles the raw trees).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Sequence

import numpy as np
import sympy as sp
from IPython.display import Markdown, Math, display

__all__ = [
    "angle_symbols",
    "equation",
    "latex",
    "markdown",
    "math",
    "table",
    "tidy",
    "tidy_matrix",
    "vanishes",
]


def _angle_sets(q: Sequence[sp.Symbol]) -> list[list[sp.Expr]]:
    """Joint angles, and the absolute angles of consecutive parallel joints (q2, q2 + q3, ...)."""
    q = list(q)
    sets = [q]
    for i in range(1, len(q) - 1):
        sets.append(q[: i + 1] + [sum(q[i : j + 1]) for j in range(i + 1, len(q))])
    return sets


def _reduce(P: sp.Poly, pairs: Sequence[tuple[int, int]]) -> dict[tuple[int, ...], sp.Expr]:
    """P's terms with s^2 replaced by 1 - c^2 for each (s, c) pair of generator indices: a canonical
    form modulo the Pythagorean identities."""
    out: dict[tuple[int, ...], sp.Expr] = {}
    for mono, coef in P.as_dict(native=False).items():
        items = [(list(mono), coef)]
        for si, ci in pairs:
            new = []
            for m, cf in items:
                k = m[si]
                if k < 2:
                    new.append((m, cf))
                    continue
                j = k // 2  # s^k = s^(k mod 2) (1 - c^2)^j, expanded binomially
                for r in range(j + 1):
                    m2 = m.copy()
                    m2[si] = k % 2
                    m2[ci] += 2 * r
                    new.append((m2, cf * sp.binomial(j, r) * (-1) ** r))
            items = new
        for m, cf in items:
            key = tuple(m)
            out[key] = out.get(key, sp.S.Zero) + cf
    return {m: cf for m, cf in out.items() if cf != 0}


def _joint_form(expr: sp.Expr, q: Sequence[sp.Symbol], others: Sequence[sp.Symbol]):
    """expr as a reduced polynomial in s_i = sin q_i, c_i = cos q_i and the other symbols."""
    n = len(q)
    s = [sp.Dummy(f"s{i}") for i in range(n)]
    c = [sp.Dummy(f"c{i}") for i in range(n)]
    trig = {sp.sin(x): si for x, si in zip(q, s)} | {sp.cos(x): ci for x, ci in zip(q, c)}
    e = expr.xreplace(trig)
    if any(e.has(x) for x in q):  # sums of angles inside sin/cos: expand them first
        e = sp.expand_trig(expr).xreplace(trig)
    gens = [*s, *c, *others]
    return s, c, gens, _reduce(sp.Poly(e, *gens), [(i, n + i) for i in range(n)])


def _forms(
    joint: tuple, q: Sequence[sp.Symbol], angles: Sequence[sp.Expr], others: Sequence[sp.Symbol]
) -> dict[tuple[int, ...], sp.Expr]:
    """The expression as {monomial of ``others``: coefficient}, each coefficient a reduced
    polynomial in sin/cos of ``angles`` (a canonical form)."""
    n = len(q)
    s, c, gens, terms = joint
    if list(angles) != list(q):
        # sin/cos of each joint angle in terms of sin/cos of the new angles (q = A^-1 u, integral).
        u = [sp.Dummy(f"u{i}") for i in range(n)]
        A = sp.Matrix([[sp.diff(ang, qj) for qj in q] for ang in angles])
        q_of_u = A.inv() * sp.Matrix(u)
        su = [sp.Dummy(f"su{i}") for i in range(n)]
        cu = [sp.Dummy(f"cu{i}") for i in range(n)]
        to_u = {sp.sin(ui): x for ui, x in zip(u, su)} | {sp.cos(ui): x for ui, x in zip(u, cu)}
        sub = {}
        for j in range(n):
            sub[s[j]] = sp.expand_trig(sp.sin(q_of_u[j])).xreplace(to_u)
            sub[c[j]] = sp.expand_trig(sp.cos(q_of_u[j])).xreplace(to_u)
        e = sp.Add(*[cf * sp.Mul(*[g**k for g, k in zip(gens, m)]) for m, cf in terms.items()])
        s, c = su, cu
        gens = [*s, *c, *others]
        terms = _reduce(sp.Poly(e.xreplace(sub), *gens), [(i, n + i) for i in range(n)])
    back = {si: sp.sin(ang) for si, ang in zip(s, angles)} | {ci: sp.cos(ang) for ci, ang in zip(c, angles)}
    k = 2 * n
    out: dict[tuple[int, ...], sp.Expr] = {}
    for mono, coef in terms.items():
        t = sp.Mul(*[g**m for g, m in zip(gens[:k], mono[:k])]).xreplace(back)
        out[mono[k:]] = out.get(mono[k:], sp.S.Zero) + coef * t
    return out


def _cost(e: sp.Expr, q: Sequence[sp.Symbol]) -> int:
    """Operations as the reader sees them: c_23 counts as one symbol, cos(2 q_2 + q_3) does not."""
    short = e.xreplace(angle_symbols(q))
    leftover = len(short.atoms(sp.sin, sp.cos))
    return sp.count_ops(short, visual=False) + 2 * leftover


def _check_equal(a: sp.Expr, b: sp.Expr, symbols: Iterable[sp.Symbol], seed: int = 7) -> None:
    syms = sorted(set(symbols) | a.free_symbols | b.free_symbols, key=sp.default_sort_key)
    fa = sp.lambdify(syms, a, "numpy")
    fb = sp.lambdify(syms, b, "numpy")
    rng = np.random.default_rng(seed)
    for _ in range(4):
        x = rng.uniform(-2.0, 2.0, len(syms))
        va = np.asarray(fa(*x), dtype=complex)
        vb = np.asarray(fb(*x), dtype=complex)
        if np.max(np.abs(va - vb), initial=0.0) > 1e-9 * max(1.0, np.max(np.abs(va), initial=0.0)):
            raise AssertionError(f"tidy changed the expression: {a} -> {b}")


def tidy(expr: sp.Expr, q: Sequence[sp.Symbol], check: bool = True) -> sp.Expr:
    """An expression equal to ``expr`` (polynomial in sin/cos of the joint angles ``q``), grouped by
    the monomials of its other symbols, each coefficient in the shortest of a few normal forms
    (in the joint angles, or in the absolute angles q_2, q_2 + q_3 of parallel joints)."""
    expr = sp.sympify(expr)
    q = list(q)
    if not any(expr.has(x) for x in q):
        return sp.factor_terms(sp.expand(expr))
    others = sorted(expr.free_symbols - set(q), key=sp.default_sort_key)
    joint = _joint_form(expr, q, others)
    forms = [_forms(joint, q, angles, others) for angles in _angle_sets(q)]
    out = sp.S.Zero
    for mono in sorted(set().union(*forms), key=str):
        best = min((sp.factor_terms(f.get(mono, sp.S.Zero)) for f in forms), key=lambda c: _cost(c, q))
        out += sp.Mul(*[x**m for x, m in zip(others, mono)]) * best
    if check:
        _check_equal(expr, out, q)
    return out


def vanishes(M: sp.Matrix | sp.Expr, q: Sequence[sp.Symbol]) -> bool:
    """Whether every entry is identically zero: its reduced polynomial form (canonical modulo
    sin^2 + cos^2 = 1) has no terms. An exact test, not a numerical one."""
    entries = list(M) if isinstance(M, sp.MatrixBase) else [M]
    for e in entries:
        e = sp.sympify(e)
        others = sorted(e.free_symbols - set(q), key=sp.default_sort_key)
        if _joint_form(e, q, others)[3]:
            return False
    return True


def tidy_matrix(M: sp.Matrix, q: Sequence[sp.Symbol]) -> sp.Matrix:
    out = M.applyfunc(lambda e: tidy(e, q, check=False))
    _check_equal(sp.ImmutableMatrix(M), sp.ImmutableMatrix(out), q)
    return out


def angle_symbols(q: Sequence[sp.Symbol]) -> dict[sp.Expr, sp.Symbol]:
    """cos q_2 -> c_2, sin(q_2 + q_3) -> s_23, for every sum of consecutive joint angles."""
    out: dict[sp.Expr, sp.Symbol] = {}
    q = list(q)
    for i, j in itertools.combinations_with_replacement(range(len(q)), 2):
        angle = sum(q[i : j + 1])
        tag = "".join(str(k + 1) for k in range(i, j + 1))
        # Named to sort after the parameters and rates in a product: pi_5 qd_2 c_23.
        out[sp.cos(angle)] = sp.Symbol(f"zc{tag}")
        out[sp.sin(angle)] = sp.Symbol(f"zs{tag}")
    return out


_NAMES = [
    (re.compile(r"^qd(\d+)$"), r"\dot{{q}}_{{{0}}}"),
    (re.compile(r"^qdd(\d+)$"), r"\ddot{{q}}_{{{0}}}"),
    (re.compile(r"^q(\d+)$"), r"q_{{{0}}}"),
    (re.compile(r"^pi_?(\d+)$"), r"\pi_{{{0}}}"),
    (re.compile(r"^([va])(\d+)$"), r"{0}_{{{1}}}"),
    (re.compile(r"^z([cs])(\d+)$"), r"{0}_{{{1}}}"),
]


def _symbol_names(expr: sp.Basic) -> dict[sp.Symbol, str]:
    names = {}
    atoms = expr.free_symbols if hasattr(expr, "free_symbols") else set()
    for s in atoms:
        for pattern, fmt in _NAMES:
            m = pattern.match(s.name)
            if m:
                names[s] = fmt.format(*m.groups())
                break
    return names


def latex(expr: sp.Basic, q: Sequence[sp.Symbol] | None = None, gravity: float | None = None, **kw) -> str:
    """sympy's LaTeX with q-dots, pi_k, (given ``q``) the paper's c_i / s_ij abbreviations and
    (given ``gravity``) the exact number g as the letter g."""
    if isinstance(expr, sp.MatrixBase):
        expr = sp.ImmutableMatrix(expr)
    if q is not None:
        expr = expr.xreplace(angle_symbols(q))
    if gravity is not None:
        g = sp.Rational(repr(float(gravity)))
        expr = expr.xreplace({g: sp.Symbol("g"), -g: -sp.Symbol("g")})
    return sp.latex(expr, symbol_names=_symbol_names(expr), **kw)


def math(tex: str) -> None:
    display(Math(tex))


def equation(
    lhs: str, expr: sp.Basic, q: Sequence[sp.Symbol] | None = None, gravity: float | None = None
) -> None:
    """Display ``lhs = expr``; ``lhs`` is LaTeX (a name, not a formula)."""
    display(Math(f"{lhs} = {latex(expr, q, gravity)}"))


def markdown(text: str) -> None:
    display(Markdown(text))


def table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> None:
    """A Markdown table; cells are formatted with ``str`` (floats with ``:.6g``)."""

    def cell(x: object) -> str:
        return f"{x:.6g}" if isinstance(x, float) else str(x)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(x) for x in row) + " |" for row in rows]
    display(Markdown("\n".join(lines)))
