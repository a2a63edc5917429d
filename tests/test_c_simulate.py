"""The whole-run C simulators (<prefix>_simulate_<controller>) against the reference loop.

Equal to the plain Python engine (the CasADi backend's Functions, numpy laws) within 1e-9 on every
logged signal of the paper's four cases and of a disturbed case (friction, payload, a torque
disturbance and 1 kHz sampled control); the printed regressor through its C; decimated logs; the
reasons a run stops (error bound, non-finite state, a plant with no positive definite H, a closed
chain that cannot close); the simulators' refusals of bad arguments.

Cost: the Python engine takes about 7 s per simulated second, so by default it is compared over
the first 0.2 s (the motion's start, where the errors grow fastest) and the C over the whole 3 s
against the CasADi engine (itself tested equal to the Python loop in test_simulate.py); the whole
3 s against the Python loop are `make test-slow`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coopgen import load_model
from coopgen.cooperative import check_closure
from coopgen.errors import EvaluationError, InputError
from coopgen.paper.scenario import paper_controller, paper_path
from coopgen.sim import Disturbances, SimulationDiverged, reference_times, simulate
from coopgen.sim.c_engine import compiled
from coopgen.tasks import joint_reference
from coopgen.tasks.paths import LinePath

DT = 1e-4
CASES = [(path, kind) for path in ("line", "semicircle") for kind in ("adaptive", "robust")]
TOL = 1e-9


def disturbed() -> dict:
    torque = lambda t: np.outer(np.sin(2 * np.pi * 3 * t), [0.3, -0.5, 0.2])  # noqa: E731
    return {
        "control_rate": 1000.0,
        "disturbances": Disturbances(friction_percent=3.0, payload_mass=0.2, torque=torque),
    }


@pytest.fixture(scope="module")
def model():
    return load_model("paper")


@pytest.fixture(scope="module")
def refs(model):
    grid = reference_times(3.0, DT)[1]
    return {p: joint_reference(model, paper_path(p), grid) for p in ("line", "semicircle")}


def assert_same_log(a, b, tol: float = TOL) -> None:
    assert len(a.t) == len(b.t) and np.array_equal(a.t, b.t)
    assert a.signals.keys() == b.signals.keys()
    for name in ("q", "qd", "tau", "V", *a.signals, "q_des", "qdd_des"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        scale = max(1.0, float(np.abs(y).max()))
        assert np.abs(x - y).max() <= tol * scale, (name, np.abs(x - y).max())
    if b.tau_arms is not None:
        assert np.abs(a.tau_arms - b.tau_arms).max() <= tol * max(1.0, np.abs(b.tau_arms).max())


@pytest.mark.parametrize("path, kind", CASES)
def test_c_equals_the_python_loop_at_the_start_of_the_paper_cases(model, path, kind):
    ctrl = paper_controller(model, kind, path)
    c = simulate(model, paper_path(path), ctrl, duration=0.2, dt=DT, engine="c")
    py = simulate(model, paper_path(path), ctrl, duration=0.2, dt=DT, engine="python")
    assert_same_log(c, py)
    assert np.abs(c.e).max() > 1e-5  # the loop is doing something


@pytest.mark.parametrize("kind", ["adaptive", "robust", "computed_torque"])
def test_c_equals_the_python_loop_when_disturbed_and_sampled(model, kind):
    ctrl = paper_controller(model, kind, "semicircle")
    runs = [
        simulate(model, paper_path("semicircle"), ctrl, duration=0.2, dt=DT, engine=e, **disturbed())
        for e in ("c", "python")
    ]
    assert_same_log(*runs)
    held = runs[0].tau[:-1].reshape(-1, 10, 3)  # 1 kHz at dt = 1e-4: the torque held for 10 steps
    assert np.all(held == held[:, :1, :])


def test_a_control_rate_of_one_per_step_samples_once_per_step(model):
    """control_rate = 1/dt: the law once per step, held over its four RK4 stages (a controller at
    the step's rate, as a MuJoCo loop runs it), the same on every engine, and not the continuous
    law evaluated at every stage."""
    ctrl = paper_controller(model, "adaptive", "line")
    args = {"duration": 0.05, "dt": 1e-3, "plant": "table2"}
    runs = {
        e: simulate(model, paper_path("line"), ctrl, engine=e, control_rate=1e3, **args)
        for e in ("c", "casadi", "python")
    }
    assert_same_log(runs["c"], runs["python"])
    assert_same_log(runs["casadi"], runs["python"])
    log = runs["c"]
    pi, dt = model.param_sets["table2"], 1e-3

    def f(x: np.ndarray) -> np.ndarray:  # the plant under the torque held from t = 0
        return np.concatenate([x[3:], model.forward_dynamics(x[:3], x[3:], log.tau[0], pi)])

    x0 = np.concatenate([log.q[0], log.qd[0]])
    k1 = f(x0)
    k2 = f(x0 + dt / 2 * k1)
    k3 = f(x0 + dt / 2 * k2)
    k4 = f(x0 + dt * k3)
    x1 = x0 + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.abs(np.concatenate([log.q[1], log.qd[1]]) - x1).max() < 1e-12
    continuous = simulate(model, paper_path("line"), ctrl, engine="c", **args)
    assert np.array_equal(log.tau[0], continuous.tau[0])  # the same law at t = 0
    assert np.abs(log.qd[1] - continuous.qd[1]).max() > 1e-9  # then another run


@pytest.mark.parametrize("path, kind", CASES)
def test_c_equals_the_casadi_engine_over_the_whole_paper_cases(model, refs, path, kind):
    ctrl = paper_controller(model, kind, path)
    c = simulate(model, refs[path], ctrl, dt=DT, engine="c")
    assert_same_log(c, simulate(model, refs[path], ctrl, dt=DT, engine="casadi"))
    assert len(c.t) == 30001


@pytest.mark.slow
@pytest.mark.parametrize("path, kind", CASES + [("disturbed", "adaptive")])
def test_c_equals_the_python_loop_over_the_whole_runs(model, refs, path, kind):
    extra = disturbed() if path == "disturbed" else {}
    path = "line" if path == "disturbed" else path
    ctrl = paper_controller(model, kind, path)
    c = simulate(model, refs[path], ctrl, dt=DT, engine="c", **extra)
    assert_same_log(c, simulate(model, refs[path], ctrl, dt=DT, engine="python", **extra))


def test_printed_regressor_runs_in_c_as_in_casadi(model, refs):
    if not model.backend.has("printed_Y"):
        pytest.skip("no printed regressor")
    ctrl = paper_controller(model, "adaptive", "line")
    c = simulate(model, refs["line"], ctrl, dt=DT, regressor="printed_Y", engine="c")
    assert_same_log(c, simulate(model, refs["line"], ctrl, dt=DT, regressor="printed_Y", engine="casadi"))
    derived = simulate(model, refs["line"], ctrl, dt=DT)
    assert np.abs(c.e[-1, 0] - derived.e[-1, 0]) > 1e-3  # a different model: a different run


def test_decimated_log_is_every_kth_row_of_the_full_one(model, refs):
    ctrl = paper_controller(model, "robust", "line")
    full = simulate(model, refs["line"], ctrl, dt=DT)
    for k in (7, 10, 30000):
        part = simulate(model, refs["line"], ctrl, dt=DT, decimation=k)
        assert len(part.t) == 30000 // k + 1
        for name in ("t", "q", "qd", "tau", "V", "w", "u", "q_des"):
            assert np.array_equal(getattr(part, name), getattr(full, name)[::k]), (k, name)
        slow = simulate(model, refs["line"], ctrl, dt=DT, decimation=k, engine="casadi")
        assert_same_log(part, slow)
    with pytest.raises(InputError, match="decimation"):
        simulate(model, refs["line"], ctrl, dt=DT, decimation=0)


def test_a_plant_without_positive_definite_h_stops_the_run(model, refs):
    ctrl = paper_controller(model, "computed_torque", "line")
    with pytest.raises(SimulationDiverged, match="not positive definite") as info:
        simulate(model, refs["line"], ctrl, plant=np.zeros(model.n_params), dt=DT)
    assert len(info.value.log.t) == 1 and info.value.t == pytest.approx(DT)
    with pytest.raises(EvaluationError):  # the model agrees: no forward dynamics there
        model.forward_dynamics(refs["line"].q[0], np.zeros(3), np.zeros(3), np.zeros(model.n_params))


def test_a_closed_chain_that_cannot_close_stops_the_run():
    facing = load_model("facing")
    start = facing.tool_position(facing.q_nominal)
    path = LinePath(start, start + [0.0, 0.02, 0.02])
    ref = joint_reference(facing, path, reference_times(0.1, DT)[1])
    ctrl = paper_controller(facing, "computed_torque", "line")
    log = simulate(facing, ref, ctrl, duration=0.1, dt=DT)  # from the reference it runs
    assert len(log.t) == 1001 and np.abs(log.e).max() > 0
    q0 = ref.q[0] + np.array([0.0, 0.6, -0.6])
    with pytest.raises(EvaluationError):  # there the follower cannot reach its contact
        check_closure(facing, q0)
    for engine in ("c", "casadi"):  # a start outside the workspace is refused before the run
        with pytest.raises(EvaluationError, match="closed chain's workspace"):
            simulate(facing, ref, ctrl, duration=0.1, dt=DT, q0=q0, error_bound=np.inf, engine=engine)
    # pushed hard, the chain reaches the edge of its workspace: the C stops the run at the step
    # whose Runge-Kutta stages leave it, with the log so far equal to the CasADi engine's
    push = Disturbances(torque=lambda t: np.outer(np.ones_like(t), [0.0, 3000.0, -3000.0]))
    ref = joint_reference(facing, path, reference_times(0.5, DT)[1])
    run = dict(duration=0.5, dt=DT, error_bound=np.inf, disturbances=push)
    with pytest.raises(SimulationDiverged, match="closed chain's workspace") as info:
        simulate(facing, ref, ctrl, engine="c", **run)
    stopped = info.value.log
    rows = len(stopped.t)
    assert 0 < rows < 5001 and info.value.t == pytest.approx(rows * DT)
    other = simulate(facing, ref, ctrl, engine="casadi", **run)
    diff = np.abs(stopped.q - other.q[:rows]).max(axis=1)
    assert diff[: rows - 10].max() < 1e-10  # the last steps, at the edge, amplify round-off


def test_engine_c_says_what_it_cannot_run_and_auto_falls_back(model):
    ctrl = paper_controller(model, "adaptive", "line")
    given = model.backend.casadi_function("Y")
    line = paper_path("line")
    with pytest.raises(InputError, match="engine 'c': the regressor is a CasADi Function"):
        simulate(model, line, ctrl, duration=0.05, dt=DT, regressor=given, engine="c")
    auto = simulate(model, line, ctrl, duration=0.05, dt=DT, regressor=given)
    assert_same_log(auto, simulate(model, line, ctrl, duration=0.05, dt=DT, engine="casadi"))
    flipped = dataclasses.replace(ctrl, sign=-1.0)
    with pytest.raises(InputError, match="flipped adaptation law"):
        simulate(model, line, flipped, duration=0.05, dt=DT, engine="c")


def _run_args(model, steps: int = 20) -> dict:
    ctrl = paper_controller(model, "adaptive", "line").bind(model)
    n, grid = model.n, 2 * steps + 1
    return {
        "q0": model.q_nominal, "qd0": np.zeros(n), "pi_hat": ctrl.pi_hat0, "lambda": ctrl.lam,
        "kd": ctrl.kd, "kpi": ctrl.kpi, "pi_lo": ctrl.pi_lo, "pi_hi": ctrl.pi_hi, "regressor": None,
        "ref": np.tile(np.concatenate([model.q_nominal, np.zeros(2 * n)]), (grid, 1)), "dist": None,
        "plant_pi": model.param_sets["table2"], "friction": 0.0, "friction_speed": 0.01, "effort": None,
        "dt": 1e-3,
        "steps": steps, "hold": 0, "decimation": 1, "error_bound": 0.5,
    }  # fmt: skip


@pytest.mark.parametrize(
    "name, value",
    [("steps", 0), ("hold", -1), ("decimation", -1), ("dt", 0.0), ("dt", np.nan), ("friction", 1.5),
     ("friction_speed", 0.0), ("error_bound", 0.0), ("error_bound", np.nan), ("ref", np.nan),
     ("q0", np.inf), ("plant_pi", np.nan), ("kpi", 0.0), ("pi_lo", None), ("effort", -1.0),
     ("effort", np.nan)],
)  # fmt: skip
def test_simulator_refuses_each_bad_argument_by_its_position(model, name, value):
    backend = compiled(model)
    spec = paper_controller(model, "adaptive", "line").simulation
    args = _run_args(model)
    if name == "effort":  # no clip by default: one limit below zero, or not a number
        args[name] = np.array([100.0, value, 100.0])
    elif isinstance(args[name], np.ndarray) and value is not None:
        args[name] = args[name].copy()
        args[name].flat[len(args[name].flat) // 2] = value
    else:
        args[name] = value
    with pytest.raises(
        InputError, match=rf"argument {name!r} is invalid: .* \(C error -{spec.inputs.index(name) + 1}\)"
    ):
        backend.run(spec.name, *[args[a] for a in spec.inputs])
    good = _run_args(model)
    code, out = backend.run(spec.name, *[good[a] for a in spec.inputs])
    assert code == 0 and out[-1] == 20  # stopped_at = steps: the run completed
