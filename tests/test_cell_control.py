"""Controllers in a cell's object space: the SO(3) error and its rate against finite differences,
the pose reference's consistency, the adapter's refusals, and closed loops on coopgen's own plant:
computed torque with the true model tracks exactly, the adaptive law's V never increases, and
flipping either law's sign makes the run worse."""

from __future__ import annotations

import numpy as np
import pytest
from cells import cell_folder

import coopgen
from coopgen.control import CASADI, NUMPY, AdaptiveController, ComputedTorqueController, RobustController
from coopgen.errors import InputError
from coopgen.objectspace import scenario
from coopgen.objectspace.control import ObjectSpace
from coopgen.objectspace.geometry import (
    axis_angle,
    orientation_energy,
    orientation_error,
    orientation_error_rate,
    quaternion_matrix,
)
from coopgen.objectspace.reference import lift_turn_set_down, object_reference
from coopgen.objectspace.simulate import simulate_cell

QUICK = (0.8, 1.0, 0.8)  # s: lift, turn, set down of the short runs


@pytest.fixture(scope="module")
def ur5():
    return coopgen.load_model(cell_folder("two-ur5"))


def test_orientation_error_rate_and_energy_against_finite_differences() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        R0, Rd0 = (
            axis_angle(rng.normal(size=3) / np.sqrt(3), 1.0),
            axis_angle(rng.normal(size=3) / np.sqrt(3), 0.7),
        )
        w, wd = rng.normal(size=3), rng.normal(size=3)

        def at(t: float, R0=R0, Rd0=Rd0, w=w, wd=wd) -> tuple[np.ndarray, np.ndarray]:
            return axis_angle(wd / np.linalg.norm(wd), t * np.linalg.norm(wd)) @ Rd0, axis_angle(
                w / np.linalg.norm(w), t * np.linalg.norm(w)
            ) @ R0

        h = 1e-6
        (Rd_p, R_p), (Rd_m, R_m) = at(h), at(-h)
        fd = (orientation_error(NUMPY, Rd_p, R_p) - orientation_error(NUMPY, Rd_m, R_m)) / (2 * h)
        assert np.abs(orientation_error_rate(NUMPY, Rd0, R0, wd, w) - fd).max() < 1e-7
        psi_rate = (orientation_energy(NUMPY, Rd_p, R_p) - orientation_energy(NUMPY, Rd_m, R_m)) / (2 * h)
        assert abs(psi_rate - 2 * orientation_error(NUMPY, Rd0, R0) @ (wd - w)) < 1e-7
        assert orientation_energy(NUMPY, Rd0, R0) >= 0


def test_pose_reference_is_its_own_derivative_and_rests_at_the_waypoints(ur5) -> None:
    path = lift_turn_set_down(ur5.x_nominal[:3], times=QUICK)
    dt = 1e-4
    t = np.arange(0, path.duration + 0.5, dt)
    ref = object_reference(path, ur5.x_nominal[7:], t)
    rate = np.array([ur5.pose_rate(x, xi) for x, xi in zip(ref.x[::500], ref.xi[::500])])
    fd = np.gradient(ref.x, dt, axis=0)[::500]
    assert np.abs(rate - fd).max() < 1e-5
    # central differences are off by jerk x dt where the quintic's jerk jumps (a segment's ends)
    assert np.abs(np.gradient(ref.xi, dt, axis=0) - ref.xidot)[5:-5].max() < 5e-3
    assert np.allclose(ref.xi[0], 0) and np.allclose(ref.xi[-1], 0) and np.allclose(ref.x[0], ur5.x_nominal)
    end = quaternion_matrix(NUMPY, ref.x[-1, 3:7])
    assert np.allclose(end, axis_angle(np.array([0.0, 0, 1]), np.pi / 2), atol=1e-12)
    assert np.allclose(ref.x[-1, :3], ur5.x_nominal[:3])
    top = np.argmin(np.abs(t - QUICK[0]))
    assert np.isclose(ref.x[top, 2], ur5.x_nominal[2] + 0.2)


def test_object_space_binding_checks_the_rotation_gains(ur5) -> None:
    lam, kd = scenario.gains(ur5)
    kd = kd.copy()
    kd[4] *= 2
    with pytest.raises(InputError, match=r"rotation's entries \(4-6\) need equal lam_j \* kd_j"):
        ObjectSpace(ComputedTorqueController(lam, kd, "nominal")).bind(ur5)
    with pytest.raises(InputError, match="lam: expected shape"):
        ObjectSpace(ComputedTorqueController(np.ones(3), np.ones(3), "nominal")).bind(ur5)


def test_reference_step_is_the_law_the_closed_loop_runs(ur5) -> None:
    """The numpy reference and the CasADi graph of the same ObjectSpace law agree."""
    import casadi as ca

    ctrl = scenario.controllers(ur5)["adaptive"].bind(ur5)
    rng = np.random.default_rng(1)
    x = ur5.x_nominal + np.r_[rng.uniform(-0.02, 0.02, 3), np.zeros(4)]
    xi, ref = rng.normal(0, 0.1, ur5.n), object_reference(lift_turn_set_down(ur5.x_nominal[:3]), [], [3.0])
    r = (ref.x[0], ref.xi[0], ref.xidot[0])
    F, rate = ctrl.reference_step(ur5, x, xi, *r, ctrl.initial_state())
    X, XI, S = ca.SX.sym("x", ur5.nx), ca.SX.sym("xi", ur5.n), ca.SX.sym("s", ur5.n_params)
    Y = ur5.backend.casadi_function("cell_regressor")
    out = ctrl.control(CASADI, Y, X, XI, tuple(ca.DM(v) for v in r), S)
    g = ca.Function("g", [X, XI, S], [out.tau, out.rate])
    F2, rate2 = (np.array(v).ravel() for v in g(x, xi, ctrl.initial_state()))
    assert (
        np.abs(F - F2).max() < 1e-10 * np.abs(F).max()
        and np.abs(rate - rate2).max() < 1e-10 * np.abs(rate).max()
    )


def test_computed_torque_with_the_true_model_tracks_exactly(ur5) -> None:
    lam, kd = scenario.gains(ur5)
    path = lift_turn_set_down(ur5.x_nominal[:3], times=QUICK)
    log = simulate_cell(ur5, path, ObjectSpace(ComputedTorqueController(lam, kd, "nominal")), duration=2.0)
    assert np.abs(log.position_error).max() < 1e-9 and np.abs(log.orientation_error).max() < 1e-9
    W = [np.vstack(ur5.arm_maps(x)) for x in log.x[::400]]
    for Wk, tau, F in zip(W, log.tau_arms[::400], log.F[::400]):
        assert np.abs(Wk.T @ tau - F).max() < 1e-9 * np.abs(F).max()


def test_adaptive_lyapunov_function_never_increases(ur5) -> None:
    """V = 1/2 sigma^T Lambda sigma + position, orientation (c Psi) and parameter terms, with the
    plant the model: V' <= 0 (eq. 22), also where the projection holds an estimate at its bound."""
    path = lift_turn_set_down(ur5.x_nominal[:3], times=QUICK)
    log = simulate_cell(ur5, path, scenario.controllers(ur5)["adaptive"], duration=3.0)
    p = scenario.parameters(ur5)
    at_bound = np.isclose(log.pi_hat, p.lower) | np.isclose(log.pi_hat, p.upper)
    print(f"V: {log.V[0]:.4g} -> {log.V[-1]:.4g}, largest step {np.diff(log.V).max():.3g}")
    assert log.V[-1] < 0.95 * log.V[0]
    assert np.diff(log.V).max() <= 1e-12 * log.V[0]
    assert at_bound[-1].any() and not at_bound[-1].all()  # the projection acts, on some estimates


def rms_error(log) -> float:
    return float(np.sqrt(np.mean(np.sum(log.position_error**2, axis=1))))


def test_flipping_either_law_makes_the_run_worse(ur5) -> None:
    path = lift_turn_set_down(ur5.x_nominal[:3], times=QUICK)
    p = scenario.parameters(ur5)
    lam, kd = scenario.gains(ur5)
    runs = {}
    for sign in (1.0, -1.0):
        laws = {
            "adaptive": AdaptiveController(lam, kd, p.kpi, p.pi0, p.lower, p.upper, sign=sign),
            "robust": RobustController(lam, kd, p.pi0, p.rho, scenario.EPS, sign=sign),
        }
        for name, law in laws.items():
            runs[name, sign] = rms_error(simulate_cell(ur5, path, ObjectSpace(law), duration=3.0))
    print({k: f"{v * 1e3:.4f} mm" for k, v in runs.items()})
    for name in ("adaptive", "robust"):
        assert runs[name, -1.0] > 1.5 * runs[name, 1.0]


def test_the_engine_is_checked(ur5) -> None:
    ctrl = scenario.controllers(ur5)["computed_torque"]
    path = lift_turn_set_down(ur5.x_nominal[:3], times=QUICK)
    with pytest.raises(
        InputError, match="engine: 'c' cannot run computed_torque on two-ur5: the model is loaded"
    ):
        simulate_cell(ur5, path, ctrl, duration=0.01, engine="c")
    with pytest.raises(InputError, match="engine: 'python' is not one of auto, c, casadi"):
        simulate_cell(ur5, path, ctrl, duration=0.01, engine="python")
