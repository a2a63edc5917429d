"""Physical properties of the generated dynamics at 1000 random states, and energy conservation in
free motion (tau = 0) integrated with fixed-step RK4."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from coopgen import load_model

SYSTEMS = ["paper-arm", "general-3dof", "planar-2link"]
STATES = 1000


@pytest.fixture(scope="module", params=SYSTEMS)
def model(request):
    return load_model(request.param)


def _states(model, seed: int, count: int = STATES):
    """count random states as (count, n) arrays: q over a full turn, rates up to 3 rad/s."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (count, model.n))
    qd, v, a = (rng.uniform(-3.0, 3.0, (count, model.n)) for _ in range(3))
    return q, qd, v, a


def _hdot(model):
    """H'(q, q') = sum_k dH/dq_k q'_k, by the chain rule (CasADi's exact directional derivative of
    the generated H)."""
    H = model.backend.casadi_function("H")
    q, qd = ca.SX.sym("q", model.n), ca.SX.sym("qd", model.n)
    pi = ca.SX.sym("pi", model.n_params)
    Hq = H(q, pi)
    return ca.Function("Hdot", [q, qd, pi], [ca.reshape(ca.jtimes(ca.vec(Hq), q, qd), model.n, model.n)])


def test_H_symmetric_positive_definite(model, evaluate_many):
    q, *_ = _states(model, 1)
    H = evaluate_many(model, "H", q, model.param_sets["nominal"])
    worst_asym = np.abs(H - H.transpose(0, 2, 1)).max()
    worst_eig = np.linalg.eigvalsh(H).min()
    print(f"\n{model.name}: max |H - H^T| = {worst_asym:.2e}, min eig H = {worst_eig:.3e}")
    assert worst_asym <= 1e-14
    assert worst_eig > 0


def test_Hdot_minus_2C_is_skew(model, evaluate_many):
    pi = model.param_sets["nominal"]
    q, qd, _, _ = _states(model, 2)
    N = evaluate_many(_hdot(model), q, qd, pi) - 2 * evaluate_many(model, "C", q, qd, pi)
    worst = np.abs(N + N.transpose(0, 2, 1)).max()
    scale = np.abs(N).max()
    print(f"\n{model.name}: max |N + N^T| = {worst:.2e} (max |N| = {scale:.2e})")
    assert scale > 1e-3  # the check is not vacuous
    assert worst <= 1e-12


def test_Hdot_by_finite_differences(model, evaluate_many):
    """The chain-rule H' above is the time derivative along q' (central differences)."""
    pi = model.param_sets["nominal"]
    h = 1e-6
    q, qd, _, _ = _states(model, 3)
    fd = (evaluate_many(model, "H", q + h * qd, pi) - evaluate_many(model, "H", q - h * qd, pi)) / (2 * h)
    np.testing.assert_allclose(evaluate_many(_hdot(model), q, qd, pi), fd, rtol=0, atol=1e-8)


def test_regressor_times_pi_is_the_dynamics(model, evaluate_many):
    q, qd, v, a = _states(model, 4)
    Y = evaluate_many(model, "Y", q, qd, v, a)
    rng = np.random.default_rng(4)
    worst = 0.0
    # The identity is linear in pi: any pi, not only physical ones.
    for pi in (model.param_sets["nominal"], rng.uniform(-1.0, 1.0, model.n_params)):
        lhs = Y @ pi
        H = evaluate_many(model, "H", q, pi)
        C = evaluate_many(model, "C", q, qd, pi)
        G = evaluate_many(model, "G", q, pi)[:, :, 0]
        rhs = np.einsum("sij,sj->si", H, a) + np.einsum("sij,sj->si", C, v) + G
        worst = max(worst, (np.abs(lhs - rhs).max(axis=1) / np.maximum(1.0, np.abs(rhs).max(axis=1))).max())
    print(f"\n{model.name}: max |Y pi - (H a + C v + G)| / max(1, |.|) = {worst:.2e}")
    assert worst <= 1e-12


def test_inverse_and_forward_dynamics_agree(model):
    for q, qd, _, a in zip(*_states(model, 5, count=100)):
        tau = model.inverse_dynamics(q, qd, a)
        np.testing.assert_allclose(tau, model.H(q) @ a + model.C(q, qd) @ qd + model.G(q), atol=1e-11)
        np.testing.assert_allclose(model.forward_dynamics(q, qd, tau), a, rtol=0, atol=1e-9)


# --- energy in free motion --------------------------------------------------------------------
def _potential(name: str, pinocchio_arm):
    """V(q) independent of the generated code: hand formulas for the paper and planar arms (up to
    a constant), Pinocchio's for the general arm."""
    g = 9.81
    if name == "paper-arm":
        m2, m3, l2, lc2, lc3 = 3.0, 1.0, 0.4, 0.2, 0.15
        return lambda q: g * (m2 * lc2 * np.sin(q[1]) + m3 * (l2 * np.sin(q[1]) + lc3 * np.sin(q[1] + q[2])))
    if name == "planar-2link":
        m1, m2, l1, lc1, lc2 = 2.0, 1.5, 1.0, 0.45, 0.35
        return lambda q: g * (m1 * lc1 * np.sin(q[0]) + m2 * (l1 * np.sin(q[0]) + lc2 * np.sin(q[0] + q[1])))
    import pinocchio as pin

    arm = pinocchio_arm(name)
    return lambda q: pin.computePotentialEnergy(arm.model, arm.data, np.asarray(q, dtype=float))


def _rk4_trajectory(model, x0: np.ndarray, dt: float, steps: int) -> np.ndarray:
    """Fixed-step RK4 on x = (q, q') with tau = 0, run inside CasADi (mapaccum) for speed."""
    n = model.n
    fd = model.backend.casadi_function("forward_dynamics")
    pi = ca.DM(model.param_sets["nominal"])
    x = ca.SX.sym("x", 2 * n)

    def f(x):
        return ca.vertcat(x[n:], fd(x[:n], x[n:], ca.DM.zeros(n), pi))

    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    step = ca.Function("step", [x], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    traj = np.asarray(step.mapaccum(steps)(x0))
    return np.hstack([x0[:, None], traj]).T


@pytest.mark.parametrize("name", SYSTEMS)
def test_energy_conserved_in_free_motion(name, pinocchio_arm, evaluate_many):
    model = load_model(name)
    potential = _potential(name, pinocchio_arm)
    n = model.n
    rng = np.random.default_rng(6)
    dt, steps = 5e-4, 4000  # 2 s
    for _ in range(3):
        x0 = np.concatenate([rng.uniform(-np.pi, np.pi, n), rng.uniform(-2.0, 2.0, n)])
        traj = _rk4_trajectory(model, x0, dt, steps)
        H = evaluate_many(model, "H", traj[:, :n], model.param_sets["nominal"])
        kinetic = 0.5 * np.einsum("si,sij,sj->s", traj[:, n:], H, traj[:, n:])
        energy = kinetic + np.array([potential(x[:n]) for x in traj])
        # Relative to the kinetic energy's peak, the energy actually traded with gravity; dividing
        # by E(0) would depend on where the potential's zero is.
        drift = np.abs(energy - energy[0]).max() / kinetic.max()
        swing = np.ptp(kinetic) / kinetic.max()
        print(f"\n{name}: relative energy drift over 2 s = {drift:.2e} (kinetic swing {swing:.2f})")
        assert swing > 0.1  # the motion really exchanges energy
        assert drift < 1e-8
