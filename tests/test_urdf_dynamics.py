"""A URDF arm with a prismatic joint, a fixed joint between two moving links, turned inertial
frames, massless frame links and off-axis joints, imported and derived by the Lagrangian
derivation, against Pinocchio built from the same file (pin.buildModelFromUrdf, the same lock):
H, C (Christoffel vs computeCoriolisMatrix), G, inverse and forward dynamics, the regressor, the
tool pose and the 6 x n Jacobian, within 1e-10 relative at 1000 random states."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from coopgen_derive.derive.kinematics import chain_kinematics
from coopgen_derive.derive.system import DerivedSystem, derive_arm
from coopgen_derive.describe.urdf import load_urdf
from pinocchio_twin import configuration, urdf_model
from urdf_files import SLIDER_ARM, SLIDER_LOCKS, SLIDER_TIP, inertial, joint, link, robot

STATES = 1000
TOL = 1e-10


@dataclass
class Derived:
    system: DerivedSystem
    pi: np.ndarray
    f: dict[str, Any]  # lambdified H, C, G, Y, pose, J
    model: Any
    data: Any
    frame: int


@pytest.fixture(scope="module")
def slider(tmp_path_factory) -> Derived:
    path = tmp_path_factory.mktemp("urdf") / "slider_arm.urdf"
    path.write_text(SLIDER_ARM)
    desc = load_urdf(path, tip=SLIDER_TIP, locks=SLIDER_LOCKS)
    s = derive_arm(desc, lagrangian=True)
    kin = chain_kinematics(desc)
    f = {
        "H": sp.lambdify([s.q, s.pi], s.H, cse=True),
        "C": sp.lambdify([s.q, s.qd, s.pi], s.C, cse=True),
        "G": sp.lambdify([s.q, s.pi], s.G, cse=True),
        "Y": sp.lambdify([s.q, s.qd, s.v, s.a], s.Y, cse=True),
        "pose": sp.lambdify([s.q], sp.Matrix.hstack(kin.tool_rotation, kin.tool_position), cse=True),
        "J": sp.lambdify([s.q], kin.tool_geometric_jacobian, cse=True),
    }
    model, data = urdf_model(path, SLIDER_LOCKS)
    return Derived(s, np.array(s.param_sets["nominal"]), f, model, data, model.getFrameId(SLIDER_TIP))


def _states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        yield (
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-3, 3, n),
            rng.uniform(-5, 5, n),
            rng.uniform(-20, 20, n),
        )


class Worst:
    """The largest error relative to max(1, |Pinocchio's value|), per quantity."""

    def __init__(self) -> None:
        self.err: dict[str, float] = {}

    def __call__(self, key: str, ours, theirs) -> None:
        ours, theirs = np.asarray(ours, dtype=float), np.asarray(theirs, dtype=float)
        assert ours.shape == theirs.shape, (key, ours.shape, theirs.shape)
        e = float(np.abs(ours - theirs).max()) / max(1.0, float(np.abs(theirs).max()))
        self.err[key] = max(self.err.get(key, 0.0), e)


def test_the_import_is_the_arm_pinocchio_reads(slider):
    """Four moving joints (prismatic, revolute, continuous, revolute); the nominal standard
    parameters are Pinocchio's dynamic parameters of the merged bodies, in its order."""
    m = slider.model
    assert slider.system.n == m.nv == 4
    assert [m.names[j] for j in range(1, m.njoints)] == ["slide", "shoulder", "elbow", "wrist"]
    expected = np.concatenate([m.inertias[j].toDynamicParameters() for j in range(1, m.njoints)])
    np.testing.assert_allclose(slider.pi, expected, rtol=0, atol=1e-12)


def test_dynamics_agree_with_pinocchio(slider):
    m, d, f, pi = slider.model, slider.data, slider.f, slider.pi
    worst = Worst()
    for q, qd, qdd, tau in _states(4, 21):
        x = configuration(m, q)
        H, C = np.asarray(f["H"](q, pi), dtype=float), np.asarray(f["C"](q, qd, pi), dtype=float)
        G = np.asarray(f["G"](q, pi), dtype=float).ravel()
        Hp = pin.crba(m, d, x)
        worst("H", H, np.triu(Hp) + np.triu(Hp, 1).T)  # crba fills the upper triangle
        worst("C", C, pin.computeCoriolisMatrix(m, d, x, qd))
        worst("G", G, pin.computeGeneralizedGravity(m, d, x))
        worst("rnea", H @ qdd + C @ qd + G, pin.rnea(m, d, x, qd, qdd))
        worst("aba", np.linalg.solve(H, tau - C @ qd - G), pin.aba(m, d, x, qd, tau))
        worst("Y", f["Y"](q, qd, qd, qdd), pin.computeJointTorqueRegressor(m, d, x, qd, qdd))
    print(
        "\nslider arm vs Pinocchio, worst relative error: "
        + ", ".join(f"{k} {v:.1e}" for k, v in worst.err.items())
    )
    assert max(worst.err.values()) <= TOL, worst.err


def test_tool_pose_and_jacobian_agree_with_pinocchio(slider):
    """The tool frame is the flange (fixed to the last link through a turned joint)."""
    m, d, f = slider.model, slider.data, slider.f
    worst = Worst()
    for q, *_ in _states(4, 22):
        x = configuration(m, q)
        pin.framesForwardKinematics(m, d, x)
        pose = d.oMf[slider.frame]
        worst("pose", f["pose"](q), np.hstack([pose.rotation, pose.translation[:, None]]))
        worst("J", f["J"](q), pin.computeFrameJacobian(m, d, x, slider.frame, pin.LOCAL_WORLD_ALIGNED))
    print(
        "\nslider arm tool vs Pinocchio, worst relative error: "
        + ", ".join(f"{k} {v:.1e}" for k, v in worst.err.items())
    )
    assert max(worst.err.values()) <= TOL, worst.err


def test_base_parameter_count_is_the_rank_of_pinocchios_regressor(slider):
    m, d = slider.model, slider.data
    rows = [
        pin.computeJointTorqueRegressor(m, d, configuration(m, q), qd, qdd).copy()
        for q, qd, qdd, _ in list(_states(4, 23))[:200]
    ]
    Y = np.vstack(rows)
    rank = np.linalg.matrix_rank(Y, tol=1e-9 * np.linalg.norm(Y, 2))
    assert len(slider.system.base.independent) == rank


def test_a_prismatic_joint_by_hand(tmp_path):
    """A vertical slide carrying a turning arm: H11 = m1 + m2, G1 = (m1 + m2) g, and the slide's
    own column of the tool Jacobian is its axis whatever the arm's angle."""
    text = robot(
        link("base"),
        link("sled", inertial(2.0, "0.1 0 0")),
        link("arm", inertial(0.5, "0.3 0 0")),
        joint("lift", "prismatic", "base", "sled", xyz="0 0 0.5", axis="0 0 1"),
        joint("turn", "revolute", "sled", "arm", xyz="0.2 0 0", axis="0 0 1"),
    )
    path = tmp_path / "lift.urdf"
    path.write_text(text)
    s = derive_arm(load_urdf(path), lagrangian=True)
    nominal = dict(zip(s.pi, s.param_sets["nominal"]))
    q1, q2 = s.q
    assert float(sp.simplify(s.H[0, 0].subs(nominal))) == pytest.approx(2.5, abs=1e-14)
    assert sp.simplify(s.H[0, 1].subs(nominal)) == 0  # the arm turns about the slide's axis
    assert float(s.G[0].subs(nominal)) == pytest.approx(2.5 * 9.81, abs=1e-12)
    assert s.G[1].subs(nominal) == 0
    kin = chain_kinematics(load_urdf(path))
    assert kin.tool_geometric_jacobian[:, 0] == sp.Matrix([0, 0, 1, 0, 0, 0])
    assert kin.tool_position.subs({q1: sp.Rational(1, 4), q2: 0}) == sp.Matrix(
        [sp.Rational(1, 5), 0, sp.Rational(3, 4)]
    )
