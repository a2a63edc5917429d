"""The printed appendix, Eq. 33 and Tables II-IV against the derivation: ``generated/errata.md``
and its machine-readable twin ``generated/errata.json``.

Every derived form comes from the derived "paper" system (and the one arm it is made of); every
printed form from ``printed.py``. Entries are compared in a canonical form: each coefficient (of a
parameter, a rate product or g) as a polynomial in c_i = cos q_i, s_i = sin q_i reduced by
s_i^2 = 1 - c_i^2, which is unique, so "differs" is exact and not a numerical accident. Each entry
is shown in the shorter of two such forms, in the joint angles (c3, s3) or in the absolute angle of
link 3 (c23, s23), which is the paper's notation.

Also written: ``generated/paper/printed_Y.casadi``, the printed Y0(q, q', v0, a0) as a CasADi
Function (inputs q, qd, v, a; output Y), so the runtime can run a controller on the printed
regressor without sympy.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import sympy as sp

from . import printed as P
from .description import load_arm
from .dynamics import standard_dynamics, standard_values
from .kinematics import chain_kinematics
from .regressor import _monomials
from .system import DerivedSystem

SYSTEM = "paper"
ARM = "paper-arm"
SAMPLES = 1000
SEED = 3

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


def _canonical(e: sp.Expr, others: list[sp.Symbol], mode: str) -> dict[tuple, dict[tuple, sp.Expr]]:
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


def _is_zero(e: sp.Expr) -> bool:
    return not _canonical(e, sorted(sp.sympify(e).free_symbols - {P.q1, P.q2, P.q3}, key=str), "joint")


@dataclass
class Form:
    """An entry as {monomial in the non-angle symbols: canonical coefficient}."""

    terms: dict[sp.Expr, sp.Expr]
    display: str
    latex: str


def _form(e: sp.Expr, others: list[sp.Symbol], gravity: sp.Expr | None = None) -> Form:
    joint = _canonical(e, others, "joint")
    absolute = _canonical(e, others, "absolute")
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


def _differences(printed: Form, derived: Form) -> list[dict[str, str]]:
    out = []
    for mono in sorted(set(printed.terms) | set(derived.terms), key=sp.default_sort_key):
        a, b = printed.terms.get(mono, 0), derived.terms.get(mono, 0)
        if sp.expand(a - b) != 0:
            out.append({"term": str(mono), "printed": str(a), "derived": str(b)})
    return out


def _tags(diffs: list[dict[str, str]], rates: bool) -> list[str]:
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


# --- the comparison ----------------------------------------------------------------------------
@dataclass
class Report:
    rows: list[dict[str, Any]] = field(default_factory=list)
    properties: list[dict[str, Any]] = field(default_factory=list)
    facts: list[dict[str, Any]] = field(default_factory=list)


def _to_printed_symbols(sys_: DerivedSystem, rates: str) -> dict[sp.Symbol, sp.Expr]:
    """Derived symbols -> the printed ones: pi_k -> pik; v, a -> q', q'' (for y) or v0, a0 (y0)."""
    sub: dict[sp.Symbol, sp.Expr] = dict(zip(sys_.pi, P.pi))
    sub.update(dict(zip(sys_.qd, (P.qd1, P.qd2, P.qd3))))
    if rates == "y":
        sub.update(dict(zip(sys_.v, (P.qd1, P.qd2, P.qd3))))
        sub.update(dict(zip(sys_.a, (P.qdd1, P.qdd2, P.qdd3))))
    elif rates == "y0":
        sub.update(dict(zip(sys_.v, (P.v01, P.v02, P.v03))))
        sub.update(dict(zip(sys_.a, (P.a01, P.a02, P.a03))))
    return sub


def _compare(
    report: Report,
    name: str,
    printed: sp.Matrix,
    derived: sp.Matrix,
    others: list[sp.Symbol],
    allowed: set[sp.Symbol],
    gravity: sp.Expr,
    extra_tags: dict[tuple[int, int], list[str]],
    rates: bool,
) -> int:
    count = 0
    for i in range(printed.rows):
        for j in range(printed.cols):
            pe = sp.sympify(printed[i, j])
            undefined = sorted(str(s) for s in pe.free_symbols - allowed - {P.g})
            pe_num = pe.subs(P.g, gravity)
            pf = _form(pe_num, others + [sp.Symbol(u, real=True) for u in undefined], gravity)
            df = _form(derived[i, j], others, gravity)
            diffs = _differences(pf, df)
            tags = _tags(diffs, rates) if diffs else []
            if undefined:
                tags.append(f"undefined symbol {', '.join(undefined)}")
            tags += extra_tags.get((i, j), [])
            if not diffs and not tags:
                continue
            count += 1
            shape_1 = printed.cols > 1 and printed.rows > 1
            where = f"{name}({i + 1},{j + 1})" if shape_1 else f"{name}({i + 1})"
            report.rows.append(
                {
                    "entry": where,
                    "printed": sp.sstr(printed[i, j]),
                    "derived": df.display,
                    "printed_latex": sp.latex(printed[i, j]),
                    "derived_latex": df.latex,
                    "kind": sorted(set(tags)),
                    "terms": diffs,
                }
            )
    return count


def _time_derivative(M: sp.Matrix) -> sp.Matrix:
    q = (P.q1, P.q2, P.q3)
    qd = (P.qd1, P.qd2, P.qd3)
    return sum((M.diff(qk) * qdk for qk, qdk in zip(q, qd)), sp.zeros(*M.shape))


def _sampled(f, rng: np.random.Generator, count: int, sizes: list[int], span: float = np.pi) -> list:
    return [f(*[rng.uniform(-span, span, s) for s in sizes]) for _ in range(count)]


def _pd_check(X: sp.Matrix, pi_values: list[float], gravity: float) -> dict[str, Any]:
    """Is x^T X x > 0 for all x (the symmetric part positive definite) at sampled q?"""
    f = sp.lambdify([(P.q1, P.q2, P.q3)], X.subs(dict(zip(P.pi, pi_values))), "numpy")
    rng = np.random.default_rng(SEED)
    worst, failures = np.inf, 0
    for _ in range(SAMPLES):
        M = np.asarray(f(rng.uniform(-np.pi, np.pi, 3)), dtype=float)
        lam = float(np.linalg.eigvalsh((M + M.T) / 2)[0])
        worst = min(worst, lam)
        failures += lam <= 0
    return {"min_eigenvalue_of_symmetric_part": worst, "states_not_positive_definite": int(failures)}


def _properties(report: Report, sys_: DerivedSystem, gravity: sp.Expr, table2: list[float]) -> None:
    sub = _to_printed_symbols(sys_, "y")
    Xd, Cd, Gd = (M.xreplace(sub) for M in (sys_.H, sys_.C, sys_.G))
    Yd = sys_.Y.xreplace(sub)
    Xp, hp, Gp = P.X, P.h, P.G.subs(P.g, gravity)
    qd = sp.Matrix([P.qd1, P.qd2, P.qd3])
    qdd = sp.Matrix([P.qdd1, P.qdd2, P.qdd3])
    pi = sp.Matrix(P.pi)

    def symmetric(X):
        return [
            f"({i + 1},{j + 1})" for i in range(3) for j in range(i + 1, 3) if not _is_zero(X[i, j] - X[j, i])
        ]

    def skew(X, h):
        N = _time_derivative(X) - 2 * h
        return [
            f"({i + 1},{j + 1})" for i in range(3) for j in range(i, 3) if not _is_zero(N[i, j] + N[j, i])
        ]

    def model_rows(Y, X, h, G):
        r = Y * pi - (X * qdd + h * qd + G)
        return [f"row {i + 1}" for i in range(3) if not _is_zero(r[i])]

    Y0p = P.Y0.subs(P.g, gravity)
    Yp = P.Y.subs(P.g, gravity)
    y0_as_y = Y0p.xreplace(
        {P.v01: P.qd1, P.v02: P.qd2, P.v03: P.qd3, P.a01: P.qdd1, P.a02: P.qdd2, P.a03: P.qdd3}
    )
    consistent = [
        f"({i + 1},{j + 1})" for i in range(3) for j in range(12) if not _is_zero(y0_as_y[i, j] - Yp[i, j])
    ]
    checks = [
        ("X symmetric", symmetric(Xp), symmetric(Xd), "asymmetric pairs"),
        (
            "X' - 2h skew-symmetric",
            skew(Xp, hp),
            skew(Xd, Cd),
            "pairs (i,j) with (X' - 2h)_ij + (X' - 2h)_ji != 0",
        ),
        (
            "Y pi = X q'' + h q' + G",
            model_rows(Yp, Xp, hp, Gp),
            model_rows(Yd, Xd, Cd, Gd),
            "rows that differ",
        ),
        (
            "h q' = C q' (the Coriolis and centrifugal torques)",
            [f"row {i + 1}" for i in range(3) if not _is_zero((hp * qd - Cd * qd)[i])],
            [],
            "rows that differ",
        ),
        (
            "Y0(q, q', q', q'') = Y(q, q', q'') (the two printed regressors agree)",
            consistent,
            [],
            "entries that differ",
        ),
    ]
    for name, fails_p, fails_d, what in checks:
        report.properties.append(
            {
                "property": name,
                "printed_holds": not fails_p,
                "printed_failures": fails_p,
                "derived_holds": not fails_d,
                "derived_failures": fails_d,
                "failures_are": what,
            }
        )
    pd_p = _pd_check(Xp, table2, float(gravity))
    pd_d = _pd_check(Xd, table2, float(gravity))
    report.properties.append(
        {
            "property": f"X positive definite (pi = table2, {SAMPLES} sampled q)",
            "printed_holds": pd_p["states_not_positive_definite"] == 0,
            "printed_failures": [pd_p],
            "derived_holds": pd_d["states_not_positive_definite"] == 0,
            "derived_failures": [pd_d],
            "failures_are": "sampled states where the symmetric part of X has an eigenvalue <= 0",
        }
    )


# --- Eq. 33 and the tables -----------------------------------------------------------------------
def _dynamics_monomials(arm_path: Path) -> set[sp.Expr]:
    """The monomials in the named quantities of one arm's H and G (symbolic quantities)."""
    desc = load_arm(arm_path)
    dyn = standard_dynamics(chain_kinematics(desc), desc.gravity)
    subs = {p: v for lp, lv in zip(dyn.params, standard_values(desc)) for p, v in zip(lp, lv)}
    qs = set(desc.quantities)
    monos: set[sp.Expr] = set()
    for e in list(dyn.H) + list(dyn.G):
        monos |= {m for m, c in _monomials(sp.expand(e.subs(subs)), qs).items() if sp.expand(c) != 0}
    return monos


def _printed_number(s: str) -> tuple[Fraction, Fraction]:
    """A printed decimal and half a unit of its last printed digit."""
    digits = len(s.split(".")[1]) if "." in s else 0
    return Fraction(s), Fraction(1, 2 * 10**digits)


def _tables(report: Report, arm_path: Path, sys_: DerivedSystem, coop_desc) -> None:
    arm = load_arm(arm_path)
    qv = {s.name: s for s in arm.quantities}
    arm_exprs = arm.parameterization.expressions or []
    # Eq. 33: which printed entries are terms of the dynamics, which terms no printed entry covers.
    monos = _dynamics_monomials(arm_path)
    to_arm = {
        P.I_d: qv["Id"],
        P.m2: qv["m2"],
        P.m3: qv["m3"],
        P.lc2: qv["lc2"],
        P.lc3: qv["lc3"],
        P.l2: qv["l2"],
        P.I2: qv["I2"],
        P.I3: qv["I3"],
    }
    covered: set[sp.Expr] = set()
    bad = []
    quantities = set(arm.quantities) | {P.l1}
    for k, e in enumerate(P.EQ33[:8]):
        per_arm = sp.expand(e.xreplace(to_arm) / 2)
        ms = set(_monomials(per_arm, quantities))
        covered |= ms & monos
        if not ms <= monos:
            bad.append((k, e, sorted(map(str, ms - monos))))
    uncovered = sorted(monos - covered, key=sp.default_sort_key)
    for k, e, foreign in bad:
        derived = 2 * uncovered[0] if len(bad) == 1 and len(uncovered) == 1 else None
        tags = ["not a term of the dynamics"]
        if any(s == P.l1 for s in e.free_symbols):
            tags.append("undefined symbol l1 (the arm has d1, l2, l3)")
        report.rows.append(
            {
                "entry": f"Eq. 33 pi_{k + 1}",
                "printed": sp.sstr(e),
                "derived": sp.sstr(derived) if derived is not None else "?",
                "printed_latex": sp.latex(e),
                "derived_latex": sp.latex(derived) if derived is not None else "",
                "kind": tags,
                "terms": [
                    {
                        "term": "monomials",
                        "printed": ", ".join(foreign),
                        "derived": ", ".join(map(str, uncovered)),
                    }
                ],
            }
        )
    report.facts.append(
        {
            "fact": "Eq. 33: terms of one arm's dynamics that no printed parameter covers",
            "value": [str(m) for m in uncovered],
        }
    )

    # Table I -> Table II, with and without the factor 2.
    object_values = [coop_desc.numeric(coop_desc.symbols[n]) for n in ("Iz", "Iy", "Ix", "m_o")]
    one_arm = [float(e.subs(arm.quantities)) for e in arm_exprs] + object_values
    two_arms = [2 * x for x in one_arm[:8]] + object_values
    t2 = [_printed_number(s) for s in P.TABLE2]
    agree_one = [abs(Fraction(x).limit_denominator(10**12) - v) <= tol for x, (v, tol) in zip(one_arm, t2)]
    agree_two = [abs(Fraction(x).limit_denominator(10**12) - v) <= tol for x, (v, tol) in zip(two_arms, t2)]
    for k in range(8):
        if not agree_two[k]:
            report.rows.append(
                {
                    "entry": f"Table II pi_{k + 1}",
                    "printed": P.TABLE2[k],
                    "derived": _num(two_arms[k]),
                    "printed_latex": P.TABLE2[k],
                    "derived_latex": _num(two_arms[k]),
                    "kind": [
                        "one arm's value (Eq. 33 without the factor 2)" if agree_one[k] else "wrong value"
                    ],
                    "terms": [],
                }
            )
    report.facts.append(
        {
            "fact": "Table II = Eq. 33 (corrected) for one arm, without the factor 2, from Table I completed",
            "value": all(agree_one[:8]),
            "computed": [_num(x) for x in one_arm],
        }
    )
    t1 = {k: Fraction(v) for k, v in P.TABLE1.items()}
    for k, name in zip((8, 9, 10), ("Iz", "Iy", "Ix")):
        if t1[name] != t2[k][0]:
            report.rows.append(
                {
                    "entry": f"Table II pi_{k + 1}",
                    "printed": P.TABLE2[k],
                    "derived": f"{name} = {P.TABLE1[name]} (Table I)",
                    "printed_latex": P.TABLE2[k],
                    "derived_latex": P.TABLE1[name],
                    "kind": ["Table I and Table II disagree"],
                    "terms": [],
                }
            )
    tri = sorted(float(t1[n]) for n in ("Ix", "Iy", "Iz"))
    report.facts.append(
        {
            "fact": "Table I's object inertias (Ix, Iy, Iz) satisfy the triangle inequality of a rigid body",
            "value": tri[0] + tri[1] >= tri[2],
            "computed": f"{tri[0]} + {tri[1]} vs {tri[2]}",
        }
    )
    tri2 = sorted(float(t2[k][0]) for k in (8, 9, 10))
    report.facts.append(
        {
            "fact": "Table II's object inertias (pi_9, pi_10, pi_11) satisfy the triangle inequality",
            "value": tri2[0] + tri2[1] >= tri2[2],
            "computed": f"{tri2[0]} + {tri2[1]} vs {tri2[2]}",
        }
    )

    # Table III: the Section VII mass bounds, inertias scaled with mass.
    dm = {k: Fraction(v) for k, v in P.MASS_BOUNDS.items()}
    vals = {s.name: Fraction(str(v)) for s, v in arm.quantities.items()}
    up = dict(vals)
    up["m2"] = vals["m2"] + dm["m2"]
    up["m3"] = vals["m3"] + dm["m3"]
    up["I2"] = vals["I2"] * up["m2"] / vals["m2"]
    up["I3"] = vals["I3"] * up["m3"] / vals["m3"]
    m_o = Fraction(str(object_values[3]))
    scale = (m_o + dm["m_o"]) / m_o
    t3_calc = [
        Fraction(
            str(sp.Rational(e.subs({qv[k]: sp.Rational(v.numerator, v.denominator) for k, v in up.items()})))
        )
        for e in arm_exprs
    ]
    t3_calc += [Fraction(str(x)) * scale for x in object_values[:3]] + [m_o + dm["m_o"]]
    t3 = [_printed_number(s) for s in P.TABLE3]
    ok3 = [abs(c - v) <= tol for c, (v, tol) in zip(t3_calc, t3)]
    for k, good in enumerate(ok3):
        if not good:
            report.rows.append(
                {
                    "entry": f"Table III pi0_{k + 1}",
                    "printed": P.TABLE3[k],
                    "derived": _num(float(t3_calc[k])),
                    "printed_latex": P.TABLE3[k],
                    "derived_latex": _num(float(t3_calc[k])),
                    "kind": ["wrong value"],
                    "terms": [],
                }
            )
    report.facts.append(
        {
            "fact": "Table III = Eq. 33 for one arm with m2 + 3.6, m3 + 1.6, m_o + 0.6 (Eqs. 31-32), "
            "inertias scaled with mass, to the printed digits",
            "value": all(ok3),
            "computed": [_num(float(c)) for c in t3_calc],
        }
    )
    # Table IV: III - II.
    diff = [v3 - v2 for (v3, _), (v2, _) in zip(t3, t2)]
    t4 = [_printed_number(s) for s in P.TABLE4]
    ok4 = [abs(d - v) <= tol for d, (v, tol) in zip(diff, t4)]
    for k, good in enumerate(ok4):
        if not good:
            report.rows.append(
                {
                    "entry": f"Table IV rho_{k + 1}",
                    "printed": P.TABLE4[k],
                    "derived": _num(float(diff[k])),
                    "printed_latex": P.TABLE4[k],
                    "derived_latex": _num(float(diff[k])),
                    "kind": ["not Table III - Table II"],
                    "terms": [],
                }
            )
    report.facts.append(
        {
            "fact": "Table IV = Table III - Table II (printed values)",
            "value": all(ok4),
            "exceptions": [f"rho_{k + 1}" for k, good in enumerate(ok4) if not good],
            "computed": [_num(float(d)) for d in diff],
        }
    )


def _num(x: float) -> str:
    return f"{x:.6g}"


def _eq8_fact(report: Report, sys_: DerivedSystem, arm: DerivedSystem) -> None:
    """Eqs. 6/8 keep the first arm and the object only; the derived X has arm 2's inertia too."""
    q0 = [0.0, 0.6, -1.2]
    nominal = sys_.param_sets["nominal"]
    arm_nominal = arm.param_sets["nominal"]
    sub = dict(zip(sys_.q, q0))
    X = np.array(sys_.H.subs(dict(zip(sys_.pi, nominal))).subs(sub).evalf(), dtype=float)
    H1 = np.array(arm.H.subs(dict(zip(arm.pi, arm_nominal))).subs(dict(zip(arm.q, q0))).evalf(), dtype=float)
    J = np.array(arm.tool_jacobian.subs(dict(zip(arm.q, q0))).evalf(), dtype=float)
    m_o = nominal[sys_.param_names.index("pi12")]
    rest = X - H1 - m_o * J.T @ J
    report.facts.append(
        {
            "fact": "Eqs. 6/8 (X = H_1 + object terms) leave out arm 2: at q = (0, 0.6, -1.2), "
            "X - H_1 - m_o J^T J equals arm 2's H_2 = H_1 (the factor 2 of Eq. 33)",
            "value": bool(np.allclose(rest, H1, atol=1e-12) and np.linalg.norm(rest) > 0),
            "computed": f"|X - H_1 - m_o J^T J - H_2| = {np.abs(rest - H1).max():.1e}, "
            f"|H_2| = {np.linalg.norm(H1):.4g}",
        }
    )


# --- the printed regressor as a CasADi Function -----------------------------------------------------
PRINTED_Y_NOTE = (
    "y0(3,11) is printed as -a0 without an index; read as -a01 (y(3,11) = -q1''). g = the system's gravity."
)


def printed_regressor_function(gravity: float) -> ca.Function:
    from .emit.casadi import to_casadi

    q, qd, v, a = (ca.SX.sym(s, 3) for s in ("q", "qd", "v", "a"))
    symbols = {}
    for syms, sx in (
        ((P.q1, P.q2, P.q3), q),
        ((P.qd1, P.qd2, P.qd3), qd),
        ((P.v01, P.v02, P.v03), v),
        ((P.a01, P.a02, P.a03), a),
    ):
        for k, s in enumerate(syms):
            symbols[s] = sx[k]
    symbols[P.a0] = a[0]
    (Y,) = to_casadi([P.Y0.subs(P.g, sp.nsimplify(gravity, rational=True))], symbols)
    return ca.Function("printed_Y", [q, qd, v, a], [Y], ["q", "qd", "v", "a"], ["Y"])


# --- writing --------------------------------------------------------------------------------------
def build_report(sys_: DerivedSystem, arm: DerivedSystem, arm_path: Path, coop_path: Path) -> Report:
    from .cooperative_description import load_cooperative

    coop_desc = load_cooperative(coop_path)
    gravity = sp.nsimplify(sys_.gravity, rational=True)
    report = Report()
    pis = list(P.pi)
    qds = [P.qd1, P.qd2, P.qd3]
    base = {P.q1, P.q2, P.q3, *pis, *qds}
    Xd = sys_.H.xreplace(_to_printed_symbols(sys_, "none"))
    Cd = sys_.C.xreplace(_to_printed_symbols(sys_, "none"))
    Gd = sys_.G.xreplace(_to_printed_symbols(sys_, "none"))
    asym = {
        (i, j): ["breaks symmetry"]
        for i in range(3)
        for j in range(3)
        if i != j and not _is_zero(P.X[i, j] - P.X[j, i])
    }
    N = _time_derivative(P.X) - 2 * P.h
    skew = {}
    for i in range(3):
        for j in range(i, 3):
            if not _is_zero(N[i, j] + N[j, i]):
                skew[(i, j)] = ["breaks skew-symmetry of X' - 2h"]
                skew[(j, i)] = ["breaks skew-symmetry of X' - 2h"]
    _compare(report, "X", P.X, Xd, pis, base, gravity, asym, rates=False)
    _compare(report, "h", P.h, Cd, pis + qds, base, gravity, skew, rates=False)
    _compare(report, "G", P.G, Gd, pis, base, gravity, {}, rates=False)
    y_rates = qds + [P.qdd1, P.qdd2, P.qdd3]
    Yd = sys_.Y.xreplace(_to_printed_symbols(sys_, "y"))
    _compare(report, "y", P.Y, Yd, y_rates, base | set(y_rates), gravity, {}, rates=True)
    y0_rates = qds + [P.v01, P.v02, P.v03, P.a01, P.a02, P.a03]
    Y0d = sys_.Y.xreplace(_to_printed_symbols(sys_, "y0"))
    _compare(report, "y0", P.Y0, Y0d, y0_rates, base | set(y0_rates), gravity, {}, rates=True)
    table2 = [float(x) for x in P.TABLE2]
    _properties(report, sys_, gravity, table2)
    _tables(report, arm_path, sys_, coop_desc)
    _eq8_fact(report, sys_, arm)
    return report


def summary(report: Report) -> dict[str, Any]:
    by_kind: dict[str, int] = {}
    for row in report.rows:
        for k in row["kind"]:
            by_kind[k] = by_kind.get(k, 0) + 1
    by_matrix: dict[str, int] = {}
    for row in report.rows:
        key = row["entry"].split("(")[0] if "(" in row["entry"] else " ".join(row["entry"].split()[:-1])
        by_matrix[key] = by_matrix.get(key, 0) + 1
    return {
        "differing_entries": len(report.rows),
        "by_kind": dict(sorted(by_kind.items())),
        "by_part": dict(sorted(by_matrix.items())),
        "printed_model_fails": [p["property"] for p in report.properties if not p["printed_holds"]],
        "printed_model_holds": [p["property"] for p in report.properties if p["printed_holds"]],
        "derived_model_fails": [p["property"] for p in report.properties if not p["derived_holds"]],
    }


def _markdown(report: Report, sys_: DerivedSystem) -> str:
    s = summary(report)
    lines = [
        "# Errata: the paper's appendix, Eq. 33 and Tables II-IV against the derivation",
        "",
        "Written by `make generate` (`derivation/errata.py`) from `derivation/printed.py` (the paper as "
        f"printed) and the derived system `{sys_.name}` ({sys_.source}); do not edit.",
        "Notation: c2 = cos q2, s23 = sin(q2 + q3); qd = q', qdd = q''; pi1..pi12 as in Eq. 33. Derived "
        "forms carry the description's numbers (lengths in m, g in m/s^2 shown as g).",
        "",
        f"**{s['differing_entries']} entries differ.** By kind: "
        + ", ".join(f"{k}: {v}" for k, v in s["by_kind"].items())
        + ". By part: "
        + ", ".join(f"{k}: {v}" for k, v in s["by_part"].items())
        + ".",
        "",
        "## Properties of the printed model",
        "",
        "h is compared entry by entry with the Christoffel form C_r of the derived X (the factorisation "
        "for which X' - 2C_r is skew, as the paper's Eq. 19 needs); whether h q' gives the right torques "
        "at all is the separate check h q' = C q'. Positive definiteness of a non-symmetric X means that "
        "of its symmetric part.",
        "",
        "| property | printed | derived | failures (printed) |",
        "|---|---|---|---|",
    ]
    for p in report.properties:
        fails = p["printed_failures"]
        shown = (
            ", ".join(str(f) for f in fails)
            if fails and not isinstance(fails[0], dict)
            else (
                "; ".join(
                    f"{k} = {_num(v) if isinstance(v, float) else v}" for f in fails for k, v in f.items()
                )
            )
        )
        lines.append(
            f"| {p['property']} | {'holds' if p['printed_holds'] else 'fails'} | "
            f"{'holds' if p['derived_holds'] else 'fails'} | {shown or '-'} |"
        )
    lines += ["", "## Facts computed from the tables and equations", ""]
    for f in report.facts:
        extra = f.get("exceptions")
        value = f["value"]
        shown = ("yes" if value else "no") if isinstance(value, bool) else (", ".join(value) or "none")
        computed = f.get("computed")
        if isinstance(computed, list):
            computed = ", ".join(computed)
        lines.append(
            f"- {f['fact']}: **{shown}**"
            + (f" (differs at {', '.join(extra)})" if extra else "")
            + (f"; computed: {computed}" if computed is not None else "")
        )
    lines += ["", "## Entries that differ", "", "| entry | printed | derived | kind |", "|---|---|---|---|"]
    for r in report.rows:
        lines.append(f"| {r['entry']} | `{r['printed']}` | `{r['derived']}` | {', '.join(r['kind'])} |")
    lines += [
        "",
        f"The printed Y0 is also saved as `paper/printed_Y.casadi` (inputs q, qd, v, a): {PRINTED_Y_NOTE}",
        "",
    ]
    return "\n".join(lines)


def finish(systems: dict[str, DerivedSystem], out: Path) -> None:
    """The generate step: writes errata.md, errata.json and paper/printed_Y.casadi into ``out``."""
    if SYSTEM not in systems or ARM not in systems:
        return
    sys_, arm = systems[SYSTEM], systems[ARM]
    root = Path(__file__).resolve().parent.parent
    arm_path = root / arm.source
    coop_path = root / sys_.source
    report = build_report(sys_, arm, arm_path, coop_path)
    data = {
        "system": sys_.name,
        "source": sys_.source,
        "source_sha256": sys_.source_sha256,
        "summary": summary(report),
        "properties": report.properties,
        "facts": report.facts,
        "rows": report.rows,
        "printed_regressor": {"file": f"{SYSTEM}/printed_Y.casadi", "note": PRINTED_Y_NOTE},
    }
    (out / "errata.json").write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    (out / "errata.md").write_text(_markdown(report, sys_))
    printed_regressor_function(sys_.gravity).save(str(out / SYSTEM / "printed_Y.casadi"))
