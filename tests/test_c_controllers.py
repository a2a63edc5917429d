"""The generated C controller steps (<p>_adaptive_step, <p>_robust_step, <p>_computed_torque_step)
equal the Python forms
in coopgen.control, at random states, gains and parameters, on both sides of every branch:
projection active or not, inside and outside the robust law's boundary layer, per parameter
(Eq. 30) and with the norm bound (Eq. 27)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import GENERATED

import coopgen
from coopgen import control as controllers

SYSTEMS = sorted(json.loads((GENERATED / "index.json").read_text()))
STATES = 1500
TOL = 1e-12


def _close(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(x - ref)) / max(np.max(np.abs(ref)), 1e-300))


def _state(model: coopgen.Model, rng: np.random.Generator) -> dict[str, np.ndarray]:
    n = model.n
    base = model.q_nominal
    spread = 0.1 if model.is_cooperative else np.pi
    q = base + rng.uniform(-spread, spread, n)
    return {
        "q": q,
        "qd": rng.uniform(-1, 1, n),
        "q_des": q + rng.uniform(-0.05, 0.05, n),
        "qd_des": rng.uniform(-1, 1, n),
        "qdd_des": rng.uniform(-3, 3, n),
        "lam": rng.uniform(10, 60, n),
        "kd": rng.uniform(5, 35, n),
    }


@pytest.fixture(scope="module", params=SYSTEMS)
def models(request) -> tuple[coopgen.Model, coopgen.Model]:
    return coopgen.load_model(request.param), coopgen.load_model(request.param, backend="c")


def test_adaptive_step_equals_python(models) -> None:
    py, c = models
    rng = np.random.default_rng(11)
    nominal = py.param_sets["nominal"]
    stopped = moving = 0
    for i in range(STATES):
        s = _state(py, rng)
        kpi = rng.uniform(0.1, 10, py.n_params)
        pi_hat = nominal * rng.uniform(0.5, 1.5, py.n_params)
        box = {}
        if i % 2:
            # corners around pi_hat, some entries exactly on a bound: projection acts there when
            # the rate points outwards
            lo, hi = pi_hat - 0.1 * np.abs(pi_hat), pi_hat + 0.1 * np.abs(pi_hat)
            on = rng.integers(0, 3, py.n_params)
            lo[on == 1] = pi_hat[on == 1]
            hi[on == 2] = pi_hat[on == 2]
            box = {"pi_lo": lo, "pi_hi": hi}
        args = (s["q"], s["qd"], s["q_des"], s["qd_des"], s["qdd_des"], pi_hat, s["lam"], s["kd"], kpi)
        tau_py, rate_py = controllers.adaptive_step(py, *args, **box)
        tau_c, rate_c = c.backend.call_all("adaptive_step", *args, box.get("pi_lo"), box.get("pi_hi"))
        assert _close(tau_c, tau_py) <= TOL, (i, tau_c, tau_py)
        assert _close(rate_c, rate_py) <= TOL, (i, rate_c, rate_py)
        if box:
            free = controllers.adaptive_step(py, *args)[1]
            stopped += int(np.sum((rate_py == 0) & (free != 0)))
            moving += int(np.sum(rate_py != 0))
    assert stopped > 100 and moving > 100, (stopped, moving)


@pytest.mark.parametrize("norm_bound", [False, True])
def test_robust_step_equals_python(models, norm_bound) -> None:
    py, c = models
    rng = np.random.default_rng(12 + norm_bound)
    nominal = py.param_sets["nominal"]
    inside = outside = 0
    for i in range(STATES):
        s = _state(py, rng)
        pi0 = nominal * rng.uniform(0.5, 1.5, py.n_params)
        rho = np.abs(nominal) * rng.uniform(0.0, 1.0, py.n_params)
        # boundary layers spread over decades, so that both sides of |w| = eps occur
        eps = 10 ** rng.uniform(-3, 4 if norm_bound else 2, py.n_params)
        args = (s["q"], s["qd"], s["q_des"], s["qd_des"], s["qdd_des"], pi0, rho, eps, s["lam"], s["kd"])
        tau_py, u_py = controllers.robust_step(py, *args, norm_bound=norm_bound)
        tau_c, u_c = c.backend.call_all("robust_step", *args, norm_bound)
        assert _close(tau_c, tau_py) <= TOL, (i, tau_c, tau_py)
        assert _close(u_c, u_py) <= TOL, (i, u_c, u_py)
        _, _, v0, a0, sigma = controllers.tracking_errors(
            s["q"], s["qd"], s["q_des"], s["qd_des"], s["qdd_des"], s["lam"]
        )
        w = py.Y(s["q"], s["qd"], v0, a0).T @ sigma
        big = np.linalg.norm(w) > eps[0] if norm_bound else np.abs(w) > eps
        outside += int(np.sum(big))
        inside += int(np.sum(~big))
    assert inside > 50 and outside > 50, (inside, outside)


def test_computed_torque_step_equals_python_and_is_the_fixed_parameter_law(models) -> None:
    py, c = models
    rng = np.random.default_rng(13)
    nominal = py.param_sets["nominal"]
    for i in range(STATES):
        s = _state(py, rng)
        pi0 = nominal * rng.uniform(0.5, 1.5, py.n_params)
        ctrl = controllers.ComputedTorqueController(s["lam"], s["kd"], pi0)
        ref = (s["q"], s["qd"], s["q_des"], s["qd_des"], s["qdd_des"])
        (tau_py,) = py.controller_step(ctrl, *ref)
        (tau_c,) = c.controller_step(ctrl, *ref)
        assert _close(tau_c, tau_py) <= TOL, (i, tau_c, tau_py)
        if i % 100 == 0:  # the law itself, from H, C, G rather than the regressor
            _, _, v0, a0, sigma = controllers.tracking_errors(*ref, s["lam"])
            direct = py.H(s["q"], pi0) @ a0 + py.C(s["q"], s["qd"], pi0) @ v0 + py.G(s["q"], pi0)
            assert _close(tau_py, direct + s["kd"] * sigma) <= 1e-11
