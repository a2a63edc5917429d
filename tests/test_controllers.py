"""The control laws against their definitions written out here with H, C, G (not Y), the
projection and saturation rules case by case, the CasADi composition against numpy, and the
robust law's Lyapunov bound checked numerically step by step."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from coopgen import available_models, load_model
from coopgen.control import (
    CASADI,
    adaptive_law,
    adaptive_step,
    robust_law,
    robust_step,
    robust_ultimate_bound,
    tracking_errors,
)

SYSTEMS = [s for s in ("paper-arm", "paper") if s in available_models()]
rng = np.random.default_rng(5)


@pytest.fixture(scope="module", params=SYSTEMS)
def model(request):
    return load_model(request.param)


def _state(model):
    n = model.n
    return [rng.uniform(-1, 1, n) for _ in range(5)]


def _reference_torque(model, pi, q, qd, v0, a0):
    """H(q) a0 + C(q, q') v0 + G(q), from the model's H, C, G (not from the regressor)."""
    return model.H(q, pi) @ a0 + model.C(q, qd, pi) @ v0 + model.G(q, pi)


def test_adaptive_step_is_eqs_11_to_21(model):
    n, p = model.n, model.n_params
    lam, kd, kpi = rng.uniform(5, 50, n), rng.uniform(5, 30, n), rng.uniform(0.1, 8, p)
    for _ in range(20):
        q, qd, q_des, qd_des, qdd_des = _state(model)
        pi_hat = model.param_sets["table3"] * rng.uniform(0.5, 1.5, p)
        tau, rate = adaptive_step(model, q, qd, q_des, qd_des, qdd_des, pi_hat, lam, kd, kpi)
        e, ed = q_des - q, qd_des - qd
        v0, a0 = qd_des + lam * e, qdd_des + lam * ed
        sigma = ed + lam * e
        assert np.allclose(tau, _reference_torque(model, pi_hat, q, qd, v0, a0) + kd * sigma, atol=1e-12)
        # pi_hat' = K_pi^-1 Y^T sigma; Y^T sigma is the gradient of sigma^T (Y pi) in pi.
        grad = np.array([sigma @ _reference_torque(model, np.eye(p)[i], q, qd, v0, a0) for i in range(p)])
        assert np.allclose(rate, grad / kpi, atol=1e-12)


def test_projection_stops_at_a_bound_and_resumes_when_the_rate_turns(model):
    n, p = model.n, model.n_params
    lo, hi = model.param_sets["table2"], model.param_sets["table3"]
    lam, kd, kpi = np.full(n, 20.0), np.full(n, 10.0), np.ones(p)
    seen = {"stopped_lo": 0, "stopped_hi": 0, "moving_in": 0}
    for _ in range(50):
        q, qd, q_des, qd_des, qdd_des = _state(model)
        free = adaptive_step(model, q, qd, q_des, qd_des, qdd_des, lo, lam, kd, kpi)[1]
        at_lo = adaptive_step(model, q, qd, q_des, qd_des, qdd_des, lo, lam, kd, kpi, lo, hi)[1]
        at_hi = adaptive_step(model, q, qd, q_des, qd_des, qdd_des, hi, lam, kd, kpi, lo, hi)[1]
        inside = adaptive_step(model, q, qd, q_des, qd_des, qdd_des, (lo + hi) / 2, lam, kd, kpi, lo, hi)[1]
        free_hi = adaptive_step(model, q, qd, q_des, qd_des, qdd_des, hi, lam, kd, kpi)[1]
        free_mid = adaptive_step(model, q, qd, q_des, qd_des, qdd_des, (lo + hi) / 2, lam, kd, kpi)[1]
        for i in range(p):
            strict = lo[i] < hi[i]
            if free[i] < 0:
                assert at_lo[i] == 0.0
                seen["stopped_lo"] += 1
            elif strict:
                assert at_lo[i] == free[i]  # moving back into the box: not stopped
                seen["moving_in"] += free[i] > 0
            if free_hi[i] > 0:
                assert at_hi[i] == 0.0
                seen["stopped_hi"] += 1
            elif strict:
                assert at_hi[i] == free_hi[i]
            if strict:
                assert inside[i] == free_mid[i]  # inside the box the law is unchanged
    assert min(seen.values()) > 0  # every case occurred


def test_robust_step_is_eqs_26_and_30(model):
    n, p = model.n, model.n_params
    pi0, rho = model.param_sets["table3"], model.param_sets["table4"]
    lam, kd = rng.uniform(5, 50, n), rng.uniform(5, 30, n)
    eps = rng.uniform(0.2, 2.0, p)
    regimes = {"outside": 0, "inside": 0}
    for _ in range(40):
        q, qd, q_des, qd_des, qdd_des = (x * rng.choice([0.05, 1.0]) for x in _state(model))
        tau, u = robust_step(model, q, qd, q_des, qd_des, qdd_des, pi0, rho, eps, lam, kd)
        e, ed = q_des - q, qd_des - qd
        v0, a0, sigma = qd_des + lam * e, qdd_des + lam * ed, ed + lam * e
        w = np.array([sigma @ _reference_torque(model, np.eye(p)[i], q, qd, v0, a0) for i in range(p)])
        for i in range(p):  # Eq. 30 in its two-case form
            if abs(w[i]) > eps[i]:
                assert u[i] == pytest.approx(rho[i] * np.sign(w[i]), abs=1e-12)
                regimes["outside"] += 1
            else:
                assert u[i] == pytest.approx(rho[i] * w[i] / eps[i], abs=1e-12)
                assert abs(u[i]) <= rho[i] + 1e-15
                regimes["inside"] += rho[i] > 0 and abs(w[i]) > 0
        assert np.allclose(tau, _reference_torque(model, pi0 + u, q, qd, v0, a0) + kd * sigma, atol=1e-11)
        # Eq. 27: one norm bound.
        _, u27 = robust_step(model, q, qd, q_des, qd_des, qdd_des, pi0, rho, eps, lam, kd, norm_bound=True)
        r = np.linalg.norm(rho)
        expect = r * w / np.linalg.norm(w) if np.linalg.norm(w) > eps[0] else r * w / eps[0]
        assert np.allclose(u27, expect, atol=1e-12)
    assert min(regimes.values()) > 0


def test_bad_inputs_name_the_argument(model):
    n, p = model.n, model.n_params
    z, zp = np.zeros(n), model.param_sets["table2"]
    with pytest.raises(ValueError, match="qd_des"):
        adaptive_step(model, z, z, z, [0.0, np.nan, 0.0][:n], z, zp, z + 1, z + 1, np.ones(p))
    with pytest.raises(ValueError, match="kpi"):
        adaptive_step(model, z, z, z, z, z, zp, z + 1, z + 1, np.ones(p - 1))
    with pytest.raises(ValueError, match="pi_lo, pi_hi"):
        adaptive_step(model, z, z, z, z, z, zp, z + 1, z + 1, np.ones(p), pi_lo=zp)
    with pytest.raises(ValueError, match="eps"):
        robust_step(model, z, z, z, z, z, zp, zp, np.zeros(p), z + 1, z + 1)
    with pytest.raises(ValueError, match="rho"):
        robust_step(model, z, z, z, z, z, zp, -zp, np.ones(p), z + 1, z + 1)


def test_casadi_composition_equals_numpy(model):
    """The simulator builds the laws into CasADi graphs; they must be the same functions."""
    n, p = model.n, model.n_params
    Yf = model.backend.casadi_function("Y")
    q, qd, qdes, qddes, qdddes = (ca.SX.sym(s, n) for s in ("q", "qd", "qdes", "qddes", "qdddes"))
    ph = ca.SX.sym("ph", p)
    lam, kd, kpi = rng.uniform(5, 50, n), rng.uniform(5, 30, n), rng.uniform(0.1, 8, p)
    lo, hi = model.param_sets["table2"], model.param_sets["table3"]
    eps, rho = rng.uniform(0.2, 2, p), model.param_sets["table4"]
    _, _, v0, a0, sigma = tracking_errors(q, qd, qdes, qddes, qdddes, ca.DM(lam))
    Y = Yf(q, qd, v0, a0)
    tau_a, rate = adaptive_law(Y, sigma, ph, ca.DM(kd), ca.DM(kpi), ca.DM(lo), ca.DM(hi), CASADI)
    outs = [tau_a, rate]
    for nb in (False, True):
        tau_r, u, _ = robust_law(Y, sigma, ph, ca.DM(rho), ca.DM(eps), ca.DM(kd), nb, CASADI)
        outs += [tau_r, u]
    f = ca.Function("laws", [q, qd, qdes, qddes, qdddes, ph], outs)
    for _ in range(30):
        x = _state(model)
        pi_hat = np.where(rng.random(p) < 0.3, lo, np.where(rng.random(p) < 0.5, hi, (lo + hi) / 2))
        got = [np.asarray(o.full()).ravel() for o in f(*x, pi_hat)]
        want = list(adaptive_step(model, *x, pi_hat, lam, kd, kpi, lo, hi))
        for nb in (False, True):
            want += list(robust_step(model, *x, pi_hat, rho, eps, lam, kd, nb))
        for g, w in zip(got, want):
            assert np.allclose(g, w, atol=1e-12, rtol=1e-12)


def test_robust_bound_inequalities_hold_pointwise(model):
    """The two inequalities the bound rests on, at random states:
    (1) W = sum k_j (e'_j^2 + lambda_j^2 e_j^2) >= c V with h_max >= lambda_max(H(q)), and
    (2) -w^T (delta + u) <= d for every w and every |delta_i| <= rho_i."""
    n, p = model.n, model.n_params
    lam, kd = np.array([30.0, 30, 30][:n]), np.array([25.0, 22, 5][:n])
    rho, eps = model.param_sets["table4"], np.ones(p)
    qs = [rng.uniform(-np.pi, np.pi, n) for _ in range(200)]
    h_max = max(np.linalg.eigvalsh(model.H(q, model.param_sets["table2"])).max() for q in qs)
    bound = robust_ultimate_bound(lam, kd, rho, eps, h_max)
    for q in qs:
        H = model.H(q, model.param_sets["table2"])
        e, ed = rng.normal(size=n) * rng.choice([1e-3, 1.0]), rng.normal(size=n)
        sigma = ed + lam * e
        V = 0.5 * sigma @ H @ sigma + e @ (lam * kd * e)
        W = np.sum(kd * (ed**2 + lam**2 * e**2))
        assert W >= bound["c"] * V * (1 - 1e-12)
    # (2): for each magnitude of w on a grid and random directions, the worst delta (-rho sgn(w) per
    # parameter; -||rho|| w/||w|| for Eq. 27, where ||delta|| <= ||rho||) gives the largest -w^T (delta + u).
    zp = np.zeros(p)
    for nb in (False, True):
        d = robust_ultimate_bound(lam, kd, rho, eps, h_max, norm_bound=nb)["d"]
        worst = 0.0
        for scale in np.linspace(0.0, 3.0, 61):
            for _ in range(20):
                direction = rng.normal(size=p)
                if nb:
                    w = scale * direction / np.linalg.norm(direction)
                    delta = -np.linalg.norm(rho) * direction / np.linalg.norm(direction)
                else:
                    w = scale * np.sign(direction)
                    delta = -rho * np.sign(w)
                u = robust_law(np.eye(p), w, zp, rho, eps, zp, nb)[1]  # Y = I, sigma = w: u(w)
                worst = max(worst, float(-w @ (delta + u)))
        assert worst <= d * (1 + 1e-12)
        assert worst >= 0.99 * d  # attained (|w_i| = eps_i / 2): the bound is tight, not vacuous
