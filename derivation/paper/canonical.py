"""Canonical trigonometric forms of the appendix's entries, and how two forms differ.

Each coefficient (of a parameter, a rate product or g) is a polynomial in c_i = cos q_i, s_i = sin q_i
reduced by s_i^2 = 1 - c_i^2, which is unique, so "differs" is exact and not a numerical accident.
An entry is shown in the shorter of two such forms: in the joint angles (c3, s3) or in the absolute
angle of link 3 (c23, s23), the paper's notation.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import printed as P

_C1, _S1, _C2, _S2, _C3, _S3, _C23, _S23 = sp.symbols("c1 s1 c2 s2 c3 s3 c23 s23", real=True)


# --- canonical trigonometric forms -------------------------------------------------------------
_JOINT = ((_C1, _S1), (_C2, _S2), (_C3, _S3))


_ABSOLUTE = ((_C1, _S1), (_C2, _S2), (_C23, _S23))


_TRIG = {"joint": [x for pair in _JOINT for x in pair], "absolute": [x for pair in _ABSOLUTE for x in pair]}


def _multiple(C: sp.Symbol, S: sp.Symbol, k: int) -> tuple[sp.Expr, sp.Expr]:
    """cos(k t), sin(k t) as polynomials in C = cos t, S = sin t."""
    c, s = sp.Integer(1), sp.Integer(0)
    for _ in range(abs(k)):
        c, s = sp.expand(c * C - s * S), sp.expand(s * C + c * S)
    return (c, s) if k >= 0 else (c, -s)


def _angle(fn: sp.Basic, mode: str) -> sp.Expr:
    """sin or cos of an integer combination of q1, q2, q3 in the basis angles of ``mode``
    (joint: q1, q2, q3; absolute: q1, q2, q2 + q3)."""
    arg = sp.expand(fn.args[0])
    n = [arg.coeff(qk) for qk in (P.q1, P.q2, P.q3)]
    if sp.expand(arg - sum(nk * qk for nk, qk in zip(n, (P.q1, P.q2, P.q3)))) != 0 or not all(
        nk.is_integer for nk in n
    ):
        raise ValueError(f"not an integer combination of the joint angles: {fn}")
    n = [int(x) for x in n]
    basis = _JOINT
    if mode == "absolute":
        n = [n[0], n[1] - n[2], n[2]]
        basis = _ABSOLUTE
    c, s = sp.Integer(1), sp.Integer(0)
    for (C, S), k in zip(basis, n):
        ck, sk = _multiple(C, S, k)
        c, s = c * ck - s * sk, s * ck + c * sk
    return sp.expand(c if isinstance(fn, sp.cos) else s)


def canonical(e: sp.Expr, others: list[sp.Symbol], mode: str) -> dict[tuple, dict[tuple, sp.Expr]]:
    """{exponents of ``others``: {exponents of (c1, s1, c2, s2, c3|c23, s3|s23): coefficient}} with
    every s of degree <= 1 (s^2 = 1 - c^2): a unique representative of the entry."""
    e = sp.sympify(e)
    reps = {f: _angle(f, mode) for f in e.atoms(sp.sin, sp.cos)}
    e = e.xreplace(reps)
    trig = _TRIG[mode]
    gens = trig + list(others)
    left = e.free_symbols - set(gens)
    if left:
        raise ValueError(f"unexpected symbols {sorted(map(str, left))} in {e}")
    terms = sp.Poly(e, *gens).as_dict() if e != 0 else {}
    out: dict[tuple, dict[tuple, sp.Expr]] = {}

    def add(key: tuple, texp: tuple, coeff: sp.Expr) -> None:
        bucket = out.setdefault(key, {})
        bucket[texp] = bucket.get(texp, 0) + coeff
        if bucket[texp] == 0:
            del bucket[texp]
            if not bucket:
                del out[key]

    for exps, coeff in terms.items():
        texp, key = list(exps[: len(trig)]), tuple(exps[len(trig) :])
        # expand each s^(2j) = (1 - c^2)^j
        parts = [(tuple(texp), coeff)]
        for i in range(1, len(trig), 2):  # sine positions
            nxt = []
            for t, c in parts:
                j = t[i] // 2
                if j == 0:
                    nxt.append((t, c))
                    continue
                for r in range(j + 1):
                    t2 = list(t)
                    t2[i] = t[i] % 2
                    t2[i - 1] = t[i - 1] + 2 * r
                    nxt.append((tuple(t2), c * sp.binomial(j, r) * (-1) ** r))
            parts = nxt
        for t, c in parts:
            add(key, t, c)
    return out


def _expr(bucket: dict[tuple, sp.Expr], mode: str) -> sp.Expr:
    trig = _TRIG[mode]
    return sp.Add(*[c * sp.Mul(*[x**k for x, k in zip(trig, t)]) for t, c in bucket.items()])


def is_zero(e: sp.Expr) -> bool:
    return not canonical(e, sorted(sp.sympify(e).free_symbols - {P.q1, P.q2, P.q3}, key=str), "joint")


@dataclass
class Form:
    """An entry as {monomial in the non-angle symbols: canonical coefficient}."""

    terms: dict[sp.Expr, sp.Expr]
    display: str
    latex: str


def entry_form(e: sp.Expr, others: list[sp.Symbol], gravity: sp.Expr | None = None) -> Form:
    joint = canonical(e, others, "joint")
    absolute = canonical(e, others, "absolute")
    terms: dict[sp.Expr, sp.Expr] = {}
    shown = sp.S.Zero
    for key in sorted(joint):
        mono = sp.Mul(*[x**k for x, k in zip(others, key)])
        cj = _expr(joint[key], "joint")
        ca_ = _expr(absolute.get(key, {}), "absolute")
        terms[mono] = cj
        best = min((sp.factor_terms(cj), sp.factor_terms(ca_)), key=lambda c: (sp.count_ops(c), str(c)))
        if gravity is not None and mono == 1 and best != 0:
            best = sp.Symbol("g") * sp.factor_terms(best / gravity)
        shown += mono * best
    return Form(terms, sp.sstr(shown), sp.latex(shown))


def term_differences(printed: Form, derived: Form) -> list[dict[str, str]]:
    out = []
    for mono in sorted(set(printed.terms) | set(derived.terms), key=sp.default_sort_key):
        a, b = printed.terms.get(mono, 0), derived.terms.get(mono, 0)
        if sp.expand(a - b) != 0:
            out.append({"term": str(mono), "printed": str(a), "derived": str(b)})
    return out


def error_kinds(diffs: list[dict[str, str]], rates: bool) -> list[str]:
    tags = set()
    missing = {d["term"]: d["derived"] for d in diffs if d["printed"] == "0"}
    spurious = {d["term"]: d["printed"] for d in diffs if d["derived"] == "0"}
    wrong = [d for d in diffs if d["printed"] != "0" and d["derived"] != "0"]
    flipped = [d for d in wrong if sp.expand(sp.sympify(d["printed"]) + sp.sympify(d["derived"])) == 0]
    if flipped:
        tags.add("wrong sign")
        wrong = [d for d in wrong if d not in flipped]
    if rates:
        # A velocity where the acceleration belongs: q'_k with the coefficient that q''_k should have.
        for k in (1, 2, 3):
            for acc in (f"qdd{k}", f"a0{k}"):
                vel = f"qd{k}"
                if (
                    acc in missing
                    and vel in spurious
                    and sp.sympify(missing[acc]) == sp.sympify(spurious[vel])
                ):
                    tags.add("velocity printed for acceleration")
                    missing.pop(acc)
                    spurious.pop(vel)
    if missing:
        tags.add("missing term")
    if spurious:
        tags.add("spurious term")
    if wrong:
        tags.add("wrong coefficient")
    return sorted(tags)
