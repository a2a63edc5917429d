"""A cell's object-space model against Pinocchio's constrained dynamics of the whole closed chain.

The oracle (tests/cells.py) is built from the cell's file alone: both arms from their URDFs by
Pinocchio's own parser, the object a free-flyer body, each grasp a CONTACT_6D constraint between
the arm's tool frame and the object's grasp frame, and states made consistent by Pinocchio's
kinematics. pin.constraintDynamics with random joint torques gives every joint's and the object's
acceleration; the model gives them from F = sum_i W_i^T tau_i through Lambda, mu, g.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from cells import PinCell, cell_folder

import coopgen

pin = pytest.importorskip("pinocchio")

STATES = 500
TOL = 1e-9


@pytest.fixture(scope="module", params=["two-ur5", "two-panda"])
def cell(request):
    return coopgen.load_model(cell_folder(request.param)), PinCell(request.param)


def random_pose(model, pc: PinCell, rng: np.random.Generator):
    """An object pose and postures near the nominal ones (within reach of both arms)."""
    p = model.x_nominal[:3] + rng.uniform(-0.1, 0.1, 3)
    R = pin.exp3(rng.uniform(-0.4, 0.4, 3)) @ pc.R_nom
    posture = model.x_nominal[7:] + rng.uniform(-0.3, 0.3, model.n - 6)
    return p, R, posture, np.concatenate([p, pin.Quaternion(R).coeffs(), posture])


def test_inverse_kinematics_agrees_with_pinocchio(cell) -> None:
    model, pc = cell
    assert np.abs(np.concatenate(model.arm_configurations(model.x_nominal)) - pc.q_nom).max() < 1e-10
    rng = np.random.default_rng(3)
    for _ in range(40):
        p, R, posture, x = random_pose(model, pc, rng)
        q = pc.joints_at(p, R, posture)
        assert np.abs(np.concatenate(model.arm_configurations(x)) - q).max() < 1e-9
        assert np.abs(model.closure(x)).max() < 1e-12


def test_accelerations_match_pin_constraint_dynamics(cell) -> None:
    model, pc = cell
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(STATES):
        p, R, posture, x = random_pose(model, pc, rng)
        q = pc.joints_at(p, R, posture)
        xi = rng.normal(0, 0.5, model.n)
        qd = pc.joint_rates(q, p, R, xi)
        tau = rng.normal(0, 10, model.m)
        qdd_pin, acc_pin, _ = pc.accelerations(q, qd, p, R, xi, tau)
        W = np.vstack(model.arm_maps(x))
        xidot = model.forward_dynamics(x, xi, W.T @ tau)
        rates, qdd = model.arm_motion(x, xi, xidot)
        assert np.abs(np.concatenate(rates) - qd).max() < 1e-9 * max(1.0, np.abs(qd).max())
        ours = np.concatenate([*qdd, xidot[:6]])
        theirs = np.concatenate([qdd_pin, acc_pin])
        worst = max(worst, np.abs(ours - theirs).max() / max(1.0, np.abs(theirs).max()))
    print(f"{model.name}: worst relative |acceleration - pin.constraintDynamics| = {worst:.2e}")
    assert worst < TOL


def test_wrench_split_is_the_contact_wrenches_and_its_internal_part_moves_nothing(cell) -> None:
    model, pc = cell
    rng = np.random.default_rng(7)
    for _ in range(60):
        p, R, posture, x = random_pose(model, pc, rng)
        q = pc.joints_at(p, R, posture)
        xi = rng.normal(0, 0.5, model.n)
        qd = pc.joint_rates(q, p, R, xi)
        F = model.g(x) + rng.normal(0, 5, model.n)
        internal = rng.normal(0, 20, 6)
        plain = np.concatenate(model.distribute(x, xi, F))
        tau, wrenches = model.split_wrenches(x, xi, F, internal)
        tau = np.concatenate(tau)
        W = np.vstack(model.arm_maps(x))
        assert np.abs(W.T @ tau - F).max() < 1e-9 * np.abs(F).max()  # the same generalized force
        assert np.abs(tau - plain).max() > 1e-3  # the internal wrench is there
        qdd_0, acc_0, _ = pc.accelerations(q, qd, p, R, xi, plain)
        qdd_1, acc_1, f_pin = pc.accelerations(q, qd, p, R, xi, tau)
        scale = max(1.0, np.abs(acc_0).max(), np.abs(qdd_0).max())
        assert np.abs(acc_1 - acc_0).max() < TOL * scale and np.abs(qdd_1 - qdd_0).max() < TOL * scale
        xidot = model.forward_dynamics(x, xi, F)
        assert np.abs(acc_1 - xidot[:6]).max() < TOL * scale
        # Pinocchio's contact forces are the split's grasp wrenches, and their internal part the command
        f = np.concatenate(wrenches)
        assert np.abs(f_pin - f).max() < 1e-8 * max(1.0, np.abs(f).max())
        assert np.abs(model.internal_wrench(x, f_pin) - internal).max() < 1e-8 * max(1.0, np.abs(f).max())


def batch(model, name: str, *columns: np.ndarray) -> np.ndarray:
    f = model.backend.casadi_function(name)
    count = columns[0].shape[0]
    cols = [ca.DM(c.T) if c.ndim == 2 else ca.repmat(ca.DM(c), 1, count) for c in columns]
    out = np.asarray(f.map(count)(*cols))
    return out.reshape(f.size1_out(0), count, f.size2_out(0)).transpose(1, 0, 2)


def states(model, rng: np.random.Generator, count: int) -> np.ndarray:
    x = np.tile(model.x_nominal, (count, 1))
    x[:, :3] += rng.uniform(-0.1, 0.1, (count, 3))
    x[:, 3:7] += rng.uniform(-0.15, 0.15, (count, 4))
    x[:, 3:7] /= np.linalg.norm(x[:, 3:7], axis=1, keepdims=True)
    x[:, 7:] += rng.uniform(-0.3, 0.3, (count, model.n - 6))
    closes = np.abs(batch(model, "cell_closure", x)).max(axis=(1, 2)) < 1e-12
    assert closes.mean() > 0.95
    return x[closes]


def test_regressor_times_parameters_is_the_model_exactly(cell) -> None:
    """Y_o pi = Lambda a + mu v + g at 1000 states, for the nominal and for random parameters."""
    model, _ = cell
    rng = np.random.default_rng(11)
    x = states(model, rng, 1050)[:1000]
    xi, v, a = (rng.normal(0, 1, (len(x), model.n)) for _ in range(3))
    Y = batch(model, "cell_regressor", x, xi, v, a)
    for pi in (
        model.param_sets["nominal"],
        model.param_sets["nominal"] * rng.uniform(0.5, 1.5, model.n_params),
    ):
        L = batch(model, "cell_inertia", x, pi)
        mu = batch(model, "cell_coriolis", x, xi, pi)
        g = batch(model, "cell_gravity", x, pi)[:, :, 0]
        rhs = np.einsum("kij,kj->ki", L, a) + np.einsum("kij,kj->ki", mu, v) + g
        lhs = Y @ pi
        assert np.abs(lhs - rhs).max() < 1e-12 * np.abs(rhs).max()


def test_lambda_is_symmetric_positive_definite_and_lambda_dot_minus_two_mu_is_skew(cell) -> None:
    """Lambda'(x, xi) by differentiating the saved Function along x' = pose_rate(x, xi)."""
    model, _ = cell
    X = ca.SX.sym("x", model.nx)
    XI = ca.SX.sym("xi", model.n)
    pi = model.param_sets["nominal"]
    L = model.backend.casadi_function("cell_inertia")(X, pi)
    rate = model.backend.casadi_function("cell_pose_rate")(X, XI)
    Ldot = ca.Function("Ldot", [X, XI], [ca.reshape(ca.jacobian(ca.vec(L), X) @ rate, model.n, model.n)])
    rng = np.random.default_rng(13)
    for x in states(model, rng, 120)[:100]:
        xi = rng.normal(0, 1, model.n)
        Lam, mu = model.Lambda(x), model.mu(x, xi)
        assert np.abs(Lam - Lam.T).max() < 1e-12 * np.abs(Lam).max()
        assert np.linalg.eigvalsh(Lam).min() > 0
        N = np.array(Ldot(x, xi)) - 2 * mu
        scale = np.abs(N).max()
        assert scale > 1e-3  # not trivially zero
        assert np.abs(N + N.T).max() < 1e-9 * scale
        # and mu xi is the velocity force: F(x, xi, 0) - g
        assert np.abs(
            model.inverse_dynamics(x, xi, np.zeros(model.n)) - model.g(x) - mu @ xi
        ).max() < 1e-10 * (1 + np.abs(mu @ xi).max())
