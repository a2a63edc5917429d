"""The errata report against checks made here: the printed formulas (``derivation/printed.py``)
evaluated numerically beside the generated "paper" model, and the tables recomputed from the
description files. The report must list exactly the entries that differ, tag exactly the entries
that break symmetry or skew-symmetry, and claim exactly the property failures found here."""

from __future__ import annotations

import json
import tomllib
from fractions import Fraction
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from conftest import GENERATED
from coopgen_derive.paper import printed as P

import coopgen

ROOT = Path(__file__).resolve().parent.parent
RNG_STATES = 6


@pytest.fixture(scope="module")
def report() -> dict:
    return json.loads((GENERATED / "errata.json").read_text())


@pytest.fixture(scope="module")
def model() -> coopgen.Model:
    return coopgen.load_model("paper")


G = 9.81
QS = (P.q1, P.q2, P.q3)
QD = (P.qd1, P.qd2, P.qd3)
QDD = (P.qdd1, P.qdd2, P.qdd3)
V0 = (P.v01, P.v02, P.v03)
A0 = (P.a01, P.a02, P.a03)


def _f(M: sp.Matrix, *args):
    return sp.lambdify([*args], M.subs(P.g, G), "numpy")


X_p = _f(P.X, QS, P.pi)
h_p = _f(P.h, QS, QD, P.pi)
G_p = _f(P.G, QS, P.pi)
Y_p = _f(P.Y, QS, QD, QDD)
Y0_p = _f(P.Y0, QS, QD, V0, A0, P.a0)
Xdot_p = _f(sum((P.X.diff(qk) * qdk for qk, qdk in zip(QS, QD)), sp.zeros(3, 3)), QS, QD, P.pi)


def _arr(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _states(seed: int, count: int = RNG_STATES):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield {k: rng.uniform(-2, 2, 3) for k in ("q", "qd", "v", "a")} | {"pi": rng.uniform(0.1, 1, 12)}


# --- the properties --------------------------------------------------------------------------
def _symmetric() -> bool:
    return all(np.allclose(X := _arr(X_p(s["q"], s["pi"])), X.T, atol=1e-12) for s in _states(1))


def _skew() -> bool:
    for s in _states(2):
        N = _arr(Xdot_p(s["q"], s["qd"], s["pi"])) - 2 * _arr(h_p(s["q"], s["qd"], s["pi"]))
        if not np.allclose(N + N.T, 0, atol=1e-12):
            return False
    return True


def _model_identity() -> bool:
    for s in _states(3):
        lhs = _arr(Y_p(s["q"], s["qd"], s["a"])) @ s["pi"]
        rhs = (
            _arr(X_p(s["q"], s["pi"])) @ s["a"]
            + _arr(h_p(s["q"], s["qd"], s["pi"])) @ s["qd"]
            + _arr(G_p(s["q"], s["pi"])).ravel()
        )
        if not np.allclose(lhs, rhs, atol=1e-12):
            return False
    return True


def _coriolis(model: coopgen.Model) -> bool:
    return all(
        np.allclose(
            _arr(h_p(s["q"], s["qd"], s["pi"])) @ s["qd"],
            model.C(s["q"], s["qd"], s["pi"]) @ s["qd"],
            atol=1e-12,
        )
        for s in _states(4)
    )


def _regressors_agree() -> bool:
    return all(
        np.allclose(
            _arr(Y0_p(s["q"], s["qd"], s["qd"], s["a"], s["a"][0])),
            _arr(Y_p(s["q"], s["qd"], s["a"])),
            atol=1e-12,
        )
        for s in _states(5)
    )


def _positive_definite(table2: np.ndarray) -> bool:
    rng = np.random.default_rng(6)
    for _ in range(1000):
        X = _arr(X_p(rng.uniform(-np.pi, np.pi, 3), table2))
        if np.linalg.eigvalsh((X + X.T) / 2)[0] <= 0:
            return False
    return True


def test_the_report_claims_exactly_the_property_failures_found_here(report, model) -> None:
    table2 = np.array([float(x) for x in P.TABLE2])
    checks = {
        "X symmetric": _symmetric,
        "X' - 2h skew-symmetric": _skew,
        "Y pi = X q'' + h q' + G": _model_identity,
        "h q' = C q' (the Coriolis and centrifugal torques)": lambda: _coriolis(model),
        "Y0(q, q', q', q'') = Y(q, q', q'') (the two printed regressors agree)": _regressors_agree,
        "X positive definite (pi = table2, 1000 sampled q)": lambda: _positive_definite(table2),
    }
    claimed = {p["property"]: p["printed_holds"] for p in report["properties"]}
    assert set(claimed) == set(checks)
    found = {name: check() for name, check in checks.items()}
    assert claimed == found
    assert report["summary"]["printed_model_fails"] == [n for n in claimed if not claimed[n]]
    assert all(p["derived_holds"] for p in report["properties"])
    assert not found["X symmetric"] and not found["X' - 2h skew-symmetric"]


# --- the entries -----------------------------------------------------------------------------
def _entry_differs(which: str, i: int, j: int, model: coopgen.Model) -> bool:
    for s in _states(10 + i * 12 + j, 4):
        q, qd, v, a, pi = s["q"], s["qd"], s["v"], s["a"], s["pi"]
        if which == "X":
            p, d = _arr(X_p(q, pi))[i, j], model.H(q, pi)[i, j]
        elif which == "h":
            p, d = _arr(h_p(q, qd, pi))[i, j], model.C(q, qd, pi)[i, j]
        elif which == "G":
            p, d = _arr(G_p(q, pi)).ravel()[i], model.G(q, pi)[i]
        elif which == "y":
            p, d = _arr(Y_p(q, qd, a))[i, j], model.Y(q, qd, qd, a)[i, j]
        else:
            p, d = _arr(Y0_p(q, qd, v, a, 0.37))[i, j], model.Y(q, qd, v, a)[i, j]
        if abs(p - d) > 1e-12:
            return True
    return False


def test_the_report_lists_exactly_the_entries_that_differ(report, model) -> None:
    listed = {r["entry"] for r in report["rows"]}
    shapes = {"X": (3, 3), "h": (3, 3), "G": (3, 1), "y": (3, 12), "y0": (3, 12)}
    expected = set()
    for which, (rows, cols) in shapes.items():
        for i in range(rows):
            for j in range(cols):
                if _entry_differs(which, i, j, model):
                    expected.add(f"{which}({i + 1},{j + 1})" if cols > 1 else f"{which}({i + 1})")
    assert {e for e in listed if e.split("(")[0] in shapes} == expected


def test_symmetry_and_skew_breakers_are_tagged(report) -> None:
    kinds = {r["entry"]: r["kind"] for r in report["rows"]}
    s = next(_states(20))
    X = _arr(X_p(s["q"], s["pi"]))
    asym = {f"X({i + 1},{j + 1})" for i in range(3) for j in range(3) if abs(X[i, j] - X[j, i]) > 1e-12}
    assert asym == {e for e, k in kinds.items() if "breaks symmetry" in k}
    N = _arr(Xdot_p(s["q"], s["qd"], s["pi"])) - 2 * _arr(h_p(s["q"], s["qd"], s["pi"]))
    S = N + N.T
    skew = {f"h({i + 1},{j + 1})" for i in range(3) for j in range(3) if abs(S[i, j]) > 1e-12}
    assert skew == {e for e, k in kinds.items() if "breaks skew-symmetry of X' - 2h" in k}
    assert skew  # the printed h does break it


def test_the_velocity_for_acceleration_misprint_is_named(report) -> None:
    kinds = {r["entry"]: r["kind"] for r in report["rows"]}
    assert "velocity printed for acceleration" in kinds["y(1,1)"]  # y(1,1) = q1' where q1'' belongs
    assert any(k.startswith("undefined symbol a0") for k in kinds["y0(3,11)"])


# --- Eq. 33 and the tables ------------------------------------------------------------------
def _printed(s: str) -> tuple[float, float]:
    digits = len(s.split(".")[1]) if "." in s else 0
    return float(s), 0.5 * 10.0**-digits


def test_eq33_pi4_is_reported_with_its_correction(report) -> None:
    row = next(r for r in report["rows"] if r["entry"] == "Eq. 33 pi_4")
    assert sp.sympify(row["printed"]) == sp.sympify(str(P.EQ33[3]))
    assert sp.sympify(row["derived"]) == sp.sympify("2*m3*l2*lc3")
    # the corrected pi_4 is what the one-arm model's parameter pi4 is, and Table II's 0.06 agrees
    arm = tomllib.loads((ROOT / "derivation/models/paper-arm.toml").read_text())
    q = arm["quantities"]
    assert abs(q["m3"] * q["l2"] * q["lc3"] - float(P.TABLE2[3])) < 1e-15
    assert others_equal_printed(report)


def others_equal_printed(report) -> bool:
    return not any(r["entry"].startswith("Eq. 33") and r["entry"] != "Eq. 33 pi_4" for r in report["rows"])


def test_table_facts(report) -> None:
    facts = {f["fact"].split(":")[0].split(" (")[0]: f for f in report["facts"]}
    arm = coopgen.load_model("paper-arm").param_sets["nominal"]
    paper = coopgen.load_model("paper")
    obj = paper.param_sets["nominal"][8:]
    one_arm = list(arm) + list(obj)
    t2 = [_printed(s) for s in P.TABLE2]
    assert all(abs(x - v) <= tol for x, (v, tol) in zip(one_arm, t2))
    assert not any(abs(2 * x - v) <= tol for x, (v, tol) in zip(arm, t2))
    fact = next(f for k, f in facts.items() if k.startswith("Table II = Eq. 33"))
    assert fact["value"] is True
    listed = {r["entry"] for r in report["rows"]}
    assert {f"Table II pi_{k}" for k in range(1, 9)} <= listed
    # Table III from the Section VII bounds, inertias scaled with mass
    q = tomllib.loads((ROOT / "derivation/models/paper-arm.toml").read_text())["quantities"]
    m2, m3 = q["m2"] + 3.6, q["m3"] + 1.6
    I2, I3 = q["I2"] * m2 / q["m2"], q["I3"] * m3 / q["m3"]
    l2, lc2, lc3 = q["l2"], q["lc2"], q["lc3"]
    s = 1.1 / 0.5
    t3 = [
        q["Id"],
        m2 * lc2**2 + I2,
        m3 * l2**2,
        m3 * l2 * lc3,
        m3 * lc3**2 + I3,
        m2 * lc2,
        m3 * l2,
        m3 * lc3,
        obj[0] * s,
        obj[1] * s,
        obj[2] * s,
        1.1,
    ]
    assert all(abs(x - v) <= tol + 1e-12 for x, (v, tol) in zip(t3, [_printed(x) for x in P.TABLE3]))
    fact3 = next(f for k, f in facts.items() if k.startswith("Table III"))
    assert fact3["value"] is True
    # Table IV = III - II except rho_1
    diff = [Fraction(a) - Fraction(b) for a, b in zip(P.TABLE3, P.TABLE2)]
    off = [
        f"rho_{k + 1}"
        for k, (d, s4) in enumerate(zip(diff, P.TABLE4))
        if abs(d - Fraction(s4)) > Fraction(_printed(s4)[1])
    ]
    assert off == ["rho_1"]
    fact4 = next(f for k, f in facts.items() if k.startswith("Table IV"))
    assert fact4["value"] is False and fact4["exceptions"] == off
    # Table I's object inertias are not a rigid body's; Table II's are
    ix, iy, iz = (float(P.TABLE1[k]) for k in ("Ix", "Iy", "Iz"))
    a, b, c = sorted((ix, iy, iz))
    tri = next(f for k, f in facts.items() if k.startswith("Table I's object"))
    assert tri["value"] is (a + b >= c) is False


# --- the printed regressor as a Function -----------------------------------------------------
def test_printed_regressor_function_is_the_printed_y0() -> None:
    f = ca.Function.load(str(GENERATED / "paper" / "printed_Y.casadi"))
    assert f.name_in() == ["q", "qd", "v", "a"]
    for s in _states(30, 50):
        expected = _arr(Y0_p(s["q"], s["qd"], s["v"], s["a"], s["a"][0]))  # a0 read as a01
        assert np.allclose(np.asarray(f(s["q"], s["qd"], s["v"], s["a"])), expected, atol=1e-13)


def test_markdown_report_has_every_row(report) -> None:
    text = (GENERATED / "errata.md").read_text()
    assert f"**{report['summary']['differing_entries']} entries differ.**" in text
    for r in report["rows"]:
        assert f"| {r['entry']} |" in text


def test_runtime_serves_the_printed_regressor(model) -> None:
    from coopgen.paper.printed import printed_regressor

    Y = printed_regressor(model)
    s = next(_states(31))
    expected = _arr(Y0_p(s["q"], s["qd"], s["v"], s["a"], s["a"][0]))
    assert np.allclose(Y(s["q"], s["qd"], s["v"], s["a"]), expected, atol=1e-13)
    # the printed regressor is not the model's: with the true parameters it misses the torque
    assert not np.allclose(
        Y(s["q"], s["qd"], s["v"], s["a"]) @ s["pi"], model.Y(s["q"], s["qd"], s["v"], s["a"]) @ s["pi"]
    )
    with pytest.raises(ValueError, match="no printed regressor"):
        printed_regressor(coopgen.load_model("facing"))
