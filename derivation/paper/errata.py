"""The printed appendix, Eq. 33 and Tables II-IV against the derivation: ``generated/errata.md``
and its machine-readable twin ``generated/errata.json``.

Every derived form comes from the derived "paper" system (and the one arm it is made of); every
printed form from ``printed.py``; entries are compared in the canonical forms of ``canonical.py``.

Also written: ``generated/paper/printed_Y.casadi``, the printed Y0(q, q', v0, a0) as a CasADi
Function (inputs q, qd, v, a; output Y), so the runtime can run a controller on the printed
regressor without sympy.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import casadi as ca
import sympy as sp

from ..derive.system import DerivedSystem
from ..describe.cooperative import load_cooperative
from ..emit.casadi.printer import to_casadi
from . import printed as P
from .canonical import is_zero
from .entries import Report, check_properties, compare_entries, printed_symbols, time_derivative
from .tables import check_tables, eq8_fact, short_number

SYSTEM = "paper"
OUTPUTS = ("errata.md", "errata.json")


ARM = "paper-arm"


# --- the printed regressor as a CasADi Function -----------------------------------------------------
PRINTED_Y_NOTE = (
    "y0(3,11) is printed as -a0 without an index; read as -a01 (y(3,11) = -q1''). g = the system's gravity."
)


def printed_regressor_function(gravity: float) -> ca.Function:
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
    coop_desc = load_cooperative(coop_path)
    gravity = sp.nsimplify(sys_.gravity, rational=True)
    report = Report()
    pis = list(P.pi)
    qds = [P.qd1, P.qd2, P.qd3]
    base = {P.q1, P.q2, P.q3, *pis, *qds}
    Xd = sys_.H.xreplace(printed_symbols(sys_, "none"))
    Cd = sys_.C.xreplace(printed_symbols(sys_, "none"))
    Gd = sys_.G.xreplace(printed_symbols(sys_, "none"))
    asym = {
        (i, j): ["breaks symmetry"]
        for i in range(3)
        for j in range(3)
        if i != j and not is_zero(P.X[i, j] - P.X[j, i])
    }
    N = time_derivative(P.X) - 2 * P.h
    skew = {}
    for i in range(3):
        for j in range(i, 3):
            if not is_zero(N[i, j] + N[j, i]):
                skew[(i, j)] = ["breaks skew-symmetry of X' - 2h"]
                skew[(j, i)] = ["breaks skew-symmetry of X' - 2h"]
    compare_entries(report, "X", P.X, Xd, pis, base, gravity, asym, rates=False)
    compare_entries(report, "h", P.h, Cd, pis + qds, base, gravity, skew, rates=False)
    compare_entries(report, "G", P.G, Gd, pis, base, gravity, {}, rates=False)
    y_rates = qds + [P.qdd1, P.qdd2, P.qdd3]
    Yd = sys_.Y.xreplace(printed_symbols(sys_, "y"))
    compare_entries(report, "y", P.Y, Yd, y_rates, base | set(y_rates), gravity, {}, rates=True)
    y0_rates = qds + [P.v01, P.v02, P.v03, P.a01, P.a02, P.a03]
    Y0d = sys_.Y.xreplace(printed_symbols(sys_, "y0"))
    compare_entries(report, "y0", P.Y0, Y0d, y0_rates, base | set(y0_rates), gravity, {}, rates=True)
    table2 = [float(x) for x in P.TABLE2]
    check_properties(report, sys_, gravity, table2)
    check_tables(report, arm_path, sys_, coop_desc)
    eq8_fact(report, sys_, arm)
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


def errata_markdown(report: Report, sys_: DerivedSystem) -> str:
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
                    f"{k} = {short_number(v) if isinstance(v, float) else v}"
                    for f in fails
                    for k, v in f.items()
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
    assert sys_.path is not None and arm.path is not None
    arm_path, coop_path = arm.path, sys_.path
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
    (out / "errata.md").write_text(errata_markdown(report, sys_))


def add_printed_regressor(sys_: DerivedSystem) -> None:
    """Before "paper" is written: its functions gain ``printed_Y``, the appendix's Y0 as printed,
    so the runtime can run a controller on it."""
    if sys_.name == SYSTEM:
        sys_.functions["printed_Y"] = printed_regressor_function(sys_.gravity)
