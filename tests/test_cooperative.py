"""The reduced cooperative systems: exact structure of "paper", the properties every Lagrangian
model must have (both systems), the per-arm API, and the rejection of inconsistent descriptions."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from coopgen_derive.derive.closed_chain import derive_cooperative
from coopgen_derive.derive.system import derive_arm
from coopgen_derive.describe.arm import load_arm
from coopgen_derive.describe.cooperative import load_cooperative
from coopgen_derive.describe.fields import DescriptionError

import coopgen

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "derivation" / "models"
STATES = 1000


@pytest.fixture(scope="module")
def arm():
    return derive_arm(load_arm(MODELS / "paper-arm.toml"), lagrangian=True)


@pytest.fixture(scope="module")
def paper_sym(arm):
    return derive_cooperative(MODELS / "paper.toml", {"paper-arm": arm})


# --- "paper": exact structure -------------------------------------------------------------------
def test_paper_X_is_twice_H_plus_object_mass_times_JtJ_exactly(paper_sym, arm) -> None:
    """With pi = (2 p_arm, Iz, Iy, Ix, m_o): X = 2 H(p_arm) + m_o J^T J, as polynomials."""
    p = sp.symbols("p1:9", real=True)
    m_o, Iz, Iy, Ix = sp.symbols("m_o Iz Iy Ix", real=True)
    sub = dict(zip(paper_sym.pi, [2 * x for x in p] + [Iz, Iy, Ix, m_o]))
    X = paper_sym.H.xreplace(sub)
    H = arm.linear.H(list(p))
    J = arm.tool_jacobian
    residual = (X - 2 * H - m_o * J.T * J).applyfunc(lambda e: sp.expand(sp.expand_trig(e)))
    residual = residual.applyfunc(
        lambda e: sp.expand(e.subs(sp.sin(paper_sym.q[0]) ** 2, 1 - sp.cos(paper_sym.q[0]) ** 2))
    )
    assert residual == sp.zeros(3, 3)
    # and the gravity: G = 2 G_arm + m_o g J^T e_z
    G = paper_sym.G.xreplace(sub)
    ez = sp.Matrix([0, 0, 1])
    g = sp.nsimplify(paper_sym.gravity, rational=True)
    assert (G - 2 * arm.linear.G(list(p)) - m_o * g * J.T * ez).applyfunc(sp.expand) == sp.zeros(3, 1)


def test_paper_object_inertia_columns_are_zero(paper_sym) -> None:
    names = paper_sym.param_names
    cols = [names.index(n) for n in ("pi9", "pi10", "pi11")]
    assert all(paper_sym.Y[:, c] == sp.zeros(3, 1) for c in cols)
    assert all(paper_sym.Y[:, c] != sp.zeros(3, 1) for c in range(12) if c not in cols)
    model = coopgen.load_model("paper")
    rng = np.random.default_rng(0)
    for _ in range(50):
        Y = model.Y(*(rng.uniform(-3, 3, 3) for _ in range(4)))
        assert np.all(Y[:, cols] == 0.0)
    assert model.info.base_parameters.zero_columns == ["pi9", "pi10", "pi11"]


def test_parameter_sets_are_the_papers_tables() -> None:
    table2 = [0.03, 0.16, 0.16, 0.06, 0.03, 0.6, 0.4, 0.15, 0.012, 0.0177, 0.0105, 0.5]
    for name in ("paper", "facing"):
        model = coopgen.load_model(name)
        assert model.param_names == [f"pi{k}" for k in range(1, 13)]
        assert list(model.param_sets) == ["nominal", "table2", "table3", "table4"]
        assert np.array_equal(model.param_sets["table2"], table2)
    arm_nominal = coopgen.load_model("paper-arm").param_sets["nominal"]
    obj = [0.012, 0.0177, 0.0105, 0.5]  # Iz, Iy, Ix, m_o of the description
    assert np.allclose(
        coopgen.load_model("paper").param_sets["nominal"], list(2 * arm_nominal) + obj, atol=1e-15
    )
    assert np.allclose(
        coopgen.load_model("facing").param_sets["nominal"], list(arm_nominal) + obj, atol=1e-15
    )


# --- both systems: Lagrangian properties at random states ----------------------------------------
def _states(model: coopgen.Model, rng: np.random.Generator, count: int):
    q0 = np.array(model.info.cooperative.arms[0].q_nominal)
    spread = np.pi if model.name == "paper" else 0.2
    out = []
    while len(out) < count:
        q = q0 + rng.uniform(-spread, spread, 3)
        if "constraint_residual" in model.info.functions:
            if np.max(np.abs(model.backend.call("constraint_residual", q))) > 1e-12:
                continue
        out.append((q, rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3)))
    return out


@pytest.mark.parametrize("name", ["paper", "facing"])
def test_X_symmetric_positive_definite_skew_and_regressor(name: str) -> None:
    model = coopgen.load_model(name)
    H = model.backend.casadi_function("H")
    qs, qds, ps = ca.MX.sym("q", 3), ca.MX.sym("qd", 3), ca.MX.sym("pi", 12)
    # X' along q' by automatic differentiation of the generated X
    Xdot = ca.Function("Xdot", [qs, qds, ps], [ca.reshape(ca.jtimes(ca.vec(H(qs, ps)), qs, qds), 3, 3)])
    rng = np.random.default_rng(1)
    worst_skew = worst_y = 0.0
    physical = [model.param_sets[k] for k in ("nominal", "table2", "table3")]
    for k, (q, qd, v, a) in enumerate(_states(model, rng, STATES)):
        # positive definite for physically consistent parameters; the identities for any
        X = model.H(q, physical[k % 3])
        assert np.abs(X - X.T).max() < 1e-13
        assert np.linalg.eigvalsh(X)[0] > 0
        pi = model.param_sets["nominal"] * rng.uniform(0.5, 1.5, 12)
        X = model.H(q, pi)
        N = np.asarray(Xdot(q, qd, pi)) - 2 * model.C(q, qd, pi)
        worst_skew = max(worst_skew, np.abs(N + N.T).max())
        lhs = model.Y(q, qd, v, a) @ pi
        rhs = X @ a + model.C(q, qd, pi) @ v + model.G(q, pi)
        worst_y = max(worst_y, np.abs(lhs - rhs).max())
    assert worst_skew < 1e-11
    assert worst_y < 1e-11


@pytest.mark.parametrize("name", ["paper", "facing"])
def test_base_parameters_are_the_rank_of_the_regressor(name: str) -> None:
    model = coopgen.load_model(name)
    rng = np.random.default_rng(7)
    Y = np.vstack([model.Y(*s) for s in _states(model, rng, 40)])
    base = dataclasses.asdict(model.info.base_parameters)
    assert (
        np.linalg.matrix_rank(Y, tol=1e-9 * np.linalg.norm(Y, 2)) == base["rank"] == len(base["expressions"])
    )
    zero = [model.param_names.index(n) for n in base["zero_columns"]]
    assert np.all(np.abs(Y[:, zero]) == 0)


def test_facing_object_inertia_enters() -> None:
    model = coopgen.load_model("facing")
    assert model.info.base_parameters.zero_columns == []
    q = np.array(model.info.cooperative.arms[0].q_nominal)
    pi = model.param_sets["nominal"].copy()
    X0 = model.H(q, pi)
    pi[8] *= 2  # Iz
    assert np.abs(model.H(q, pi) - X0).max() > 1e-3


def test_single_arm_per_arm_api_is_trivial() -> None:
    model = coopgen.load_model("paper-arm")
    q, tau = np.array([0.1, 0.5, -1.0]), np.array([1.0, -2.0, 0.5])
    (qa,) = model.arm_configurations(q)
    (ta,) = model.distribute(q, np.zeros(3), tau)
    assert np.array_equal(qa, q) and np.array_equal(ta, tau)
    with pytest.raises(ValueError, match="squeeze"):
        model.distribute(q, np.zeros(3), tau, squeeze=1.0)


CLOSURE = "outside the closed chain.s workspace: a following arm cannot keep its contact"


def test_facing_outside_the_closed_chain_workspace_is_an_error() -> None:
    model = coopgen.load_model("facing")
    with pytest.raises(ValueError, match=CLOSURE):
        model.arm_configurations([0.0, 1.5, 0.0])  # arm A stretched upward: arm B cannot reach
    # The reduced dynamics there would be numbers of an open chain: refused, not returned.
    far = [0.0, 1.5, 0.0]
    for call in (
        lambda: model.H(far),
        lambda: model.C(far, np.zeros(3)),
        lambda: model.G(far),
        lambda: model.Y(far, np.zeros(3), np.zeros(3), np.zeros(3)),
        lambda: model.inverse_dynamics(far, np.zeros(3), np.zeros(3)),
        lambda: model.forward_dynamics(far, np.zeros(3), np.zeros(3)),
    ):
        with pytest.raises(ValueError, match=CLOSURE):
            call()
    with pytest.raises(ValueError, match="tau"):
        model.distribute([0.0, 0.6, -1.9], [0, 0, 0], [1.0, np.nan, 0.0])


# --- rejected descriptions ----------------------------------------------------------------------
PAPER = (MODELS / "paper.toml").read_text()


def _write(tmp_path: Path, text: str) -> Path:
    shutil.copy(MODELS / "paper-arm.toml", tmp_path / "paper-arm.toml")
    path = tmp_path / "coop.toml"
    path.write_text(text)
    return path


def test_rejects_unreachable_contact(tmp_path: Path, arm) -> None:
    path = _write(tmp_path, PAPER.replace("origin = [0.4, 0, 0.45]", "origin = [1.4, 0, 0.45]"))
    with pytest.raises(DescriptionError, match=r"coop\.toml: field 'grasps\[0\]\.at'.*cannot reach"):
        derive_cooperative(path, {"paper-arm": arm})


def test_rejects_over_constrained_grasps(tmp_path: Path) -> None:
    text = PAPER.replace('type = "point"', 'type = "rigid"').replace(
        'motion = "translation"', 'motion = "free"'
    )
    with pytest.raises(DescriptionError, match=r"field 'grasps'.*over-constrains the chain"):
        load_cooperative(_write(tmp_path, text))


def test_rejects_uncontrolled_coupled_motion(tmp_path: Path) -> None:
    text = PAPER.replace('motion = "translation"', 'motion = "free"')
    with pytest.raises(DescriptionError, match=r"field 'grasps'.*uncontrolled coupled motion.*translation"):
        load_cooperative(_write(tmp_path, text))


def test_rejects_singular_nominal_pose(tmp_path: Path, arm) -> None:
    # The contacts straight above the shoulders: the yaw joint no longer moves the tool point.
    text = PAPER.replace("origin = [0.4, 0, 0.45]", "origin = [0, 0, 0.8]")
    with pytest.raises(DescriptionError, match=r"field 'object\.nominal'.*singular at the nominal pose"):
        derive_cooperative(_write(tmp_path, text), {"paper-arm": arm})


def test_rejects_a_parameterisation_that_misses_a_term(tmp_path: Path, arm) -> None:
    # Eq. 33's pi_4 without l2 (as printed it names an undefined l1): the term m3 l2 lc3 is lost.
    text = PAPER.replace('pi4 = "2*m3*l2*lc3"', 'pi4 = "2*m3*lc3**2*d1"')
    with pytest.raises(
        DescriptionError, match=r"field 'parameters.expressions'.*l2\*lc3\*m3.*no parameter covers"
    ):
        derive_cooperative(_write(tmp_path, text), {"paper-arm": arm})


def test_rejects_an_arm_without_a_grasp_and_a_tilted_base(tmp_path: Path) -> None:
    text = PAPER.replace('arm = "b"', 'arm = "a"', 1)
    with pytest.raises(
        DescriptionError, match=r"field 'grasps\[1\]\.arm' = 'a': this arm already has a grasp"
    ):
        load_cooperative(_write(tmp_path, text))
    text = PAPER.replace(
        "base = { origin = [0, 0.25, 0], rpy = [0, 0, 0] }",
        "base = { origin = [0, 0.25, 0], rpy = [0.1, 0, 0] }",
    )
    with pytest.raises(DescriptionError, match=r"field 'arms\[1\]\.base\.rpy'.*yaw"):
        load_cooperative(_write(tmp_path, text))
