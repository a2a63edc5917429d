"""Eq. 33 and Tables I-IV recomputed from the description: which printed parameters are terms of the
dynamics, and which printed table values follow from Table I and the Section VII bounds.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import sympy as sp

from ..derive.dynamics import standard_dynamics, standard_values
from ..derive.kinematics import chain_kinematics
from ..derive.regressor import monomials
from ..derive.system import DerivedSystem
from ..describe.arm import load_arm
from . import printed as P
from .entries import Report


# --- Eq. 33 and the tables -----------------------------------------------------------------------
def dynamics_monomials(arm_path: Path) -> set[sp.Expr]:
    """The monomials in the named quantities of one arm's H and G (symbolic quantities)."""
    desc = load_arm(arm_path)
    dyn = standard_dynamics(chain_kinematics(desc), desc.gravity)
    subs = {p: v for lp, lv in zip(dyn.params, standard_values(desc)) for p, v in zip(lp, lv)}
    qs = set(desc.quantities)
    monos: set[sp.Expr] = set()
    for e in list(dyn.H) + list(dyn.G):
        monos |= {m for m, c in monomials(sp.expand(e.subs(subs)), qs).items() if sp.expand(c) != 0}
    return monos


def printed_number(s: str) -> tuple[Fraction, Fraction]:
    """A printed decimal and half a unit of its last printed digit."""
    digits = len(s.split(".")[1]) if "." in s else 0
    return Fraction(s), Fraction(1, 2 * 10**digits)


def check_tables(report: Report, arm_path: Path, sys_: DerivedSystem, coop_desc) -> None:
    arm = load_arm(arm_path)
    qv = {s.name: s for s in arm.quantities}
    arm_exprs = arm.parameterization.expressions or []
    # Eq. 33: which printed entries are terms of the dynamics, which terms no printed entry covers.
    monos = dynamics_monomials(arm_path)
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
        ms = set(monomials(per_arm, quantities))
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
    t2 = [printed_number(s) for s in P.TABLE2]
    agree_one = [abs(Fraction(x).limit_denominator(10**12) - v) <= tol for x, (v, tol) in zip(one_arm, t2)]
    agree_two = [abs(Fraction(x).limit_denominator(10**12) - v) <= tol for x, (v, tol) in zip(two_arms, t2)]
    for k in range(8):
        if not agree_two[k]:
            report.rows.append(
                {
                    "entry": f"Table II pi_{k + 1}",
                    "printed": P.TABLE2[k],
                    "derived": short_number(two_arms[k]),
                    "printed_latex": P.TABLE2[k],
                    "derived_latex": short_number(two_arms[k]),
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
            "computed": [short_number(x) for x in one_arm],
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
    t3 = [printed_number(s) for s in P.TABLE3]
    ok3 = [abs(c - v) <= tol for c, (v, tol) in zip(t3_calc, t3)]
    for k, good in enumerate(ok3):
        if not good:
            report.rows.append(
                {
                    "entry": f"Table III pi0_{k + 1}",
                    "printed": P.TABLE3[k],
                    "derived": short_number(float(t3_calc[k])),
                    "printed_latex": P.TABLE3[k],
                    "derived_latex": short_number(float(t3_calc[k])),
                    "kind": ["wrong value"],
                    "terms": [],
                }
            )
    report.facts.append(
        {
            "fact": "Table III = Eq. 33 for one arm with m2 + 3.6, m3 + 1.6, m_o + 0.6 (Eqs. 31-32), "
            "inertias scaled with mass, to the printed digits",
            "value": all(ok3),
            "computed": [short_number(float(c)) for c in t3_calc],
        }
    )
    # Table IV: III - II.
    diff = [v3 - v2 for (v3, _), (v2, _) in zip(t3, t2)]
    t4 = [printed_number(s) for s in P.TABLE4]
    ok4 = [abs(d - v) <= tol for d, (v, tol) in zip(diff, t4)]
    for k, good in enumerate(ok4):
        if not good:
            report.rows.append(
                {
                    "entry": f"Table IV rho_{k + 1}",
                    "printed": P.TABLE4[k],
                    "derived": short_number(float(diff[k])),
                    "printed_latex": P.TABLE4[k],
                    "derived_latex": short_number(float(diff[k])),
                    "kind": ["not Table III - Table II"],
                    "terms": [],
                }
            )
    report.facts.append(
        {
            "fact": "Table IV = Table III - Table II (printed values)",
            "value": all(ok4),
            "exceptions": [f"rho_{k + 1}" for k, good in enumerate(ok4) if not good],
            "computed": [short_number(float(d)) for d in diff],
        }
    )


def short_number(x: float) -> str:
    return f"{x:.6g}"


def eq8_fact(report: Report, sys_: DerivedSystem, arm: DerivedSystem) -> None:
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
