"""The printed X, h, G, y, y0 against the derived ones, entry by entry, and the model properties
(symmetry, skew-symmetry, Y pi = X q'' + h q' + G, positive definiteness) each form keeps or breaks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from ..derive.system import DerivedSystem
from . import printed as P
from .canonical import entry_form, error_kinds, is_zero, term_differences

SAMPLES = 1000


SEED = 3


# --- the comparison ----------------------------------------------------------------------------
@dataclass
class Report:
    rows: list[dict[str, Any]] = field(default_factory=list)
    properties: list[dict[str, Any]] = field(default_factory=list)
    facts: list[dict[str, Any]] = field(default_factory=list)


def printed_symbols(sys_: DerivedSystem, rates: str) -> dict[sp.Symbol, sp.Expr]:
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


def compare_entries(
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
            pf = entry_form(pe_num, others + [sp.Symbol(u, real=True) for u in undefined], gravity)
            df = entry_form(derived[i, j], others, gravity)
            diffs = term_differences(pf, df)
            tags = error_kinds(diffs, rates) if diffs else []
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


def time_derivative(M: sp.Matrix) -> sp.Matrix:
    q = (P.q1, P.q2, P.q3)
    qd = (P.qd1, P.qd2, P.qd3)
    return sum((M.diff(qk) * qdk for qk, qdk in zip(q, qd)), sp.zeros(*M.shape))


def positive_definite_check(X: sp.Matrix, pi_values: list[float], gravity: float) -> dict[str, Any]:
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


def check_properties(report: Report, sys_: DerivedSystem, gravity: sp.Expr, table2: list[float]) -> None:
    sub = printed_symbols(sys_, "y")
    Xd, Cd, Gd = (M.xreplace(sub) for M in (sys_.H, sys_.C, sys_.G))
    Yd = sys_.Y.xreplace(sub)
    Xp, hp, Gp = P.X, P.h, P.G.subs(P.g, gravity)
    qd = sp.Matrix([P.qd1, P.qd2, P.qd3])
    qdd = sp.Matrix([P.qdd1, P.qdd2, P.qdd3])
    pi = sp.Matrix(P.pi)

    def symmetric(X):
        return [
            f"({i + 1},{j + 1})" for i in range(3) for j in range(i + 1, 3) if not is_zero(X[i, j] - X[j, i])
        ]

    def skew(X, h):
        N = time_derivative(X) - 2 * h
        return [f"({i + 1},{j + 1})" for i in range(3) for j in range(i, 3) if not is_zero(N[i, j] + N[j, i])]

    def model_rows(Y, X, h, G):
        r = Y * pi - (X * qdd + h * qd + G)
        return [f"row {i + 1}" for i in range(3) if not is_zero(r[i])]

    Y0p = P.Y0.subs(P.g, gravity)
    Yp = P.Y.subs(P.g, gravity)
    y0_as_y = Y0p.xreplace(
        {P.v01: P.qd1, P.v02: P.qd2, P.v03: P.qd3, P.a01: P.qdd1, P.a02: P.qdd2, P.a03: P.qdd3}
    )
    consistent = [
        f"({i + 1},{j + 1})" for i in range(3) for j in range(12) if not is_zero(y0_as_y[i, j] - Yp[i, j])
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
            [f"row {i + 1}" for i in range(3) if not is_zero((hp * qd - Cd * qd)[i])],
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
    pd_p = positive_definite_check(Xp, table2, float(gravity))
    pd_d = positive_definite_check(Xd, table2, float(gravity))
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
