# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 3. The errata: the printed appendix against the derivation
#
# The paper's appendix prints the reduced model of the two-arm system entry by entry: the inertia
# matrix $X(q)$, the Coriolis matrix $h(q, \dot q)$, gravity $G(q)$, the regressor $y(i, j)$ of
# Eq. 9 and the regressor $y_0(i, j)$ the controllers use, together with the parameter vector
# (Eq. 33) and Tables II-IV. These are transcribed symbol for symbol, errors included, in
# `derivation/printed.py`, the only hand-typed formulas of the project. `derivation/errata.py`
# compares each entry with the derived system `"paper"` in a canonical form (every coefficient a
# polynomial in $c_i$, $s_i$ reduced by $s_i^2 = 1 - c_i^2$, which is unique, so "differs" is exact)
# and `make generate` writes the result as `generated/errata.md` and `generated/errata.json`.
#
# This notebook reads `errata.json` and shows it; nothing here is copied from the report. It then
# re-checks the report's claims independently: the printed forms against the fixture, the derived
# forms against the generated code, and the failed properties by numbers.

# %%
import json
import time

import casadi as ca
import numpy as np
import sympy as sp
from coopgen_derive.notebooks.render import equation, latex, markdown, table
from coopgen_derive.paper import printed as P

import coopgen

t_start = time.perf_counter()
model = coopgen.load_model("paper")
root = model.folder.parent
report = json.loads((root / "errata.json").read_text())
summary = report["summary"]
q = [P.q1, P.q2, P.q3]
print(
    f"{root / 'errata.json'}: {summary['differing_entries']} differing entries, "
    f"derived from {report['source']}"
)

# %% [markdown]
# ## Summary

# %%
table(["kind of error", "entries"], sorted(summary["by_kind"].items()))
table(["part of the paper", "entries that differ"], sorted(summary["by_part"].items()))

# %% [markdown]
# ## Properties of the printed model
#
# A model of a mechanical system must have a symmetric, positive definite inertia matrix, a
# Coriolis matrix for which $\dot X - 2h$ is skew-symmetric (the property Eq. 19 uses), and a
# regressor that reproduces it. The printed appendix, checked exactly (and the positive
# definiteness at sampled states with Table II's parameters):


# %%
def yes(b: bool) -> str:
    return "holds" if b else "**fails**"


def failures(p: dict) -> str:
    f = p["printed_failures"]
    if f and isinstance(f[0], dict):
        pairs = [(k, v) for d in f for k, v in d.items()]
        return "; ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in pairs)
    return ", ".join(f) if f else "-"


table(
    ["property", "printed", "derived", "where the printed model fails"],
    [
        [p["property"], yes(p["printed_holds"]), yes(p["derived_holds"]), failures(p)]
        for p in report["properties"]
    ],
)

# %% [markdown]
# The printed inertia matrix, as printed (rendered from the fixture):

# %%
equation(r"X_{\text{printed}}", P.X, q)

# %% [markdown]
# $X_{13} = \pi_9$ and $X_{31} = -\pi_{11}$ cannot both hold for a symmetric matrix; and since the
# bar only translates, its inertia ($\pi_9 \ldots \pi_{11}$) has no place in $X$ at all.
#
# ## Every entry that differs
#
# For each entry: the printed form, the derived form (in the same notation: $\pi_k$ of Eq. 33,
# $\dot q$, $\ddot q$ for $y$, $v_0$, $a_0$ for $y_0$, lengths as numbers), and the kind of error.

# %%
groups: dict[str, list[dict]] = {}
for row in report["rows"]:
    part = row["entry"].split("(")[0] if "(" in row["entry"] else " ".join(row["entry"].split()[:-1])
    groups.setdefault(part, []).append(row)

names = {
    s.name: s
    for s in [
        *q,
        P.qd1,
        P.qd2,
        P.qd3,
        P.qdd1,
        P.qdd2,
        P.qdd3,
        P.v01,
        P.v02,
        P.v03,
        P.a01,
        P.a02,
        P.a03,
        P.a0,
        P.g,
        *P.pi,
        P.l1,
        P.l2,
        P.lc2,
        P.lc3,
        P.m2,
        P.m3,
        P.I_d,
        P.I2,
        P.I3,
    ]
}
# The report writes its derived forms with the paper's abbreviations c2 = cos q2, s23 = sin(q2 + q3).
for tag, angle in (("1", P.q1), ("2", P.q2), ("3", P.q3), ("23", P.q2 + P.q3)):
    names[f"c{tag}"], names[f"s{tag}"] = sp.cos(angle), sp.sin(angle)


def parse(text: str) -> sp.Expr:
    return sp.sympify(text, locals=names)


def tex(text: str) -> str:
    """The report's form, parsed and shown in the paper's abbreviations c_2, s_23."""
    if not text or text == "?":
        return "-"
    try:
        return f"${latex(parse(text), q)}$"
    except (sp.SympifyError, SyntaxError, TypeError):
        return text


for part, rows in groups.items():
    markdown(f"### {part} ({len(rows)} entries)")
    lines = ["| entry | printed | derived | kind |", "|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['entry']} | {tex(r['printed'])} | {tex(r['derived'])} | {', '.join(r['kind'])} |")
    markdown("\n".join(lines))

# %% [markdown]
# ## Facts computed from the tables and equations

# %%
for f in report["facts"]:
    value = f["value"] if not isinstance(f["value"], list) else (", ".join(f["value"]) or "none")
    extra = f" (except {', '.join(f['exceptions'])})" if f.get("exceptions") else ""
    markdown(f"- {f['fact']}: **{value}**{extra}")

# %% [markdown]
# ## Re-checking the report
#
# 1. Every printed form in the report is the fixture's entry (the report copies nothing by hand).
# 2. Every derived form of $X$, $h$, $G$, $y$, $y_0$ in the report equals the generated code
#    (`coopgen.load_model("paper")`: `H`, `C`, `G`, `Y`) at random states and parameters.
# 3. The printed model fails exactly the properties the report lists: asymmetric pairs of $X$ and
#    the pairs where $\dot X - 2h$ is not skew, checked here by numbers (finite differences for
#    $\dot X$), not by the report's symbolic test.
# 4. The printed regressor saved for the runtime (`paper/printed_Y.casadi`) is the fixture's $y_0$.

# %%
fixture = {"X": P.X, "h": P.h, "G": P.G, "y": P.Y, "y0": P.Y0}


def index(entry: str) -> tuple[str, int, int]:
    part, rest = entry.split("(")
    ij = [int(x) - 1 for x in rest.rstrip(")").split(",")]
    return part, ij[0], ij[1] if len(ij) > 1 else 0


g = model.gravity
rng = np.random.default_rng(33)
checked = 0
worst = 0.0
for row in report["rows"]:
    if "(" not in row["entry"]:
        continue
    part, i, j = index(row["entry"])
    assert sp.expand(parse(row["printed"]) - fixture[part][i, j]) == 0, row["entry"]
    derived = parse(row["derived"]).subs(P.g, g)
    f = sp.lambdify(
        [
            q,
            [P.qd1, P.qd2, P.qd3],
            [P.v01, P.v02, P.v03],
            [P.qdd1, P.qdd2, P.qdd3],
            [P.a01, P.a02, P.a03],
            list(P.pi),
        ],
        derived,
        "numpy",
    )
    for _ in range(5):
        xq, xqd, xv, xa = (rng.uniform(-np.pi, np.pi, 3) for _ in range(4))
        xpi = rng.uniform(0.1, 2.0, 12)
        if part == "X":
            want = model.H(xq, xpi)[i, j]
        elif part == "h":
            want = model.C(xq, xqd, xpi)[i, j]
        elif part == "G":
            want = model.G(xq, xpi)[i]
        elif part == "y":
            want = model.Y(xq, xqd, xqd, xa)[i, j]
        else:
            want = model.Y(xq, xqd, xv, xa)[i, j]
        got = float(f(xq, xqd, xv, xa, xa, xpi))
        worst = max(worst, abs(got - want))
    checked += 1
print(
    f"{checked} printed forms equal the fixture; their derived forms equal the generated code to {worst:.1e}"
)
assert worst < 1e-10 and checked > 0

# %%
props = {p["property"]: p for p in report["properties"]}
pi2 = [float(x) for x in P.TABLE2]
f_X = sp.lambdify([q], P.X.subs(dict(zip(P.pi, pi2))), "numpy")


def fX(x: np.ndarray) -> np.ndarray:
    return np.asarray(f_X(x), dtype=float)


fh = sp.lambdify([q, [P.qd1, P.qd2, P.qd3]], P.h.subs(dict(zip(P.pi, pi2))), "numpy")
asym, not_skew = set(), set()
for _ in range(50):
    xq, xqd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-1, 1, 3)
    Xq = fX(xq)
    pairs = [(i, j) for i in range(3) for j in range(i + 1, 3)]
    asym |= {f"({i + 1},{j + 1})" for i, j in pairs if abs(Xq[i, j] - Xq[j, i]) > 1e-9}
    step = 1e-6
    Xdot = (fX(xq + step * xqd) - fX(xq - step * xqd)) / (2 * step)
    N = Xdot - 2 * np.asarray(fh(xq, xqd), dtype=float)
    not_skew |= {f"({i + 1},{j + 1})" for i in range(3) for j in range(i, 3) if abs(N[i, j] + N[j, i]) > 1e-5}
markdown(
    f"By numbers: asymmetric pairs of the printed $X$: {sorted(asym)}; pairs where "
    f"$\\dot X - 2h$ is not skew: {sorted(not_skew)}."
)
assert sorted(asym) == sorted(props["X symmetric"]["printed_failures"])
assert sorted(not_skew) == sorted(props["X' - 2h skew-symmetric"]["printed_failures"])
lowest = [float(np.linalg.eigvalsh((fX(x) + fX(x).T) / 2)[0]) for x in rng.uniform(-np.pi, np.pi, (500, 3))]
pd_prop = next(p for p in report["properties"] if p["property"].startswith("X positive definite"))
generated_lowest = [
    float(np.linalg.eigvalsh(model.H(x, model.param_sets["table2"]))[0])
    for x in rng.uniform(-np.pi, np.pi, (100, 3))
]
markdown(
    f"Smallest eigenvalue of the printed $X$'s symmetric part at 500 random $q$ (Table II): "
    f"{min(lowest):.4g}; of the generated $X$ at 100: {min(generated_lowest):.4g}."
)
assert (min(lowest) <= 0) == (not pd_prop["printed_holds"])
assert min(generated_lowest) > 0
assert summary["derived_model_fails"] == [] and all(p["derived_holds"] for p in report["properties"])

saved = ca.Function.load(str(root / report["printed_regressor"]["file"]))
f_y0 = sp.lambdify(
    [q, [P.qd1, P.qd2, P.qd3], [P.v01, P.v02, P.v03], [P.a01, P.a02, P.a03]],
    P.Y0.subs({P.g: g, P.a0: P.a01}),
    "numpy",
)
for _ in range(20):
    x = [rng.uniform(-np.pi, np.pi, 3) for _ in range(4)]
    assert np.allclose(np.asarray(saved(*x)), np.asarray(f_y0(*x), dtype=float), rtol=0, atol=1e-12)
markdown(
    f"`{report['printed_regressor']['file']}` equals the fixture's $y_0$ "
    f"({report['printed_regressor']['note']})"
)
print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")
