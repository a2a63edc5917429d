"""The runtime refuses what it cannot answer, in one line, the same way on both backends:
(a) every case of runtime_error_cases.py on the CasADi and the C backend (same type, same message)
and docs/errors.md's "Runtime API" table; (b) the C API's codes for a non-finite result (-101) and
a state outside the closed chain (-102), outputs untouched, and their Python messages;
(c) forward dynamics refuses exactly the parameters whose H is not positive definite (eigenvalues
as the independent truth); (d) closed chains: the planner refuses a path leaving the workspace
before any run, and a run whose state leaves it stops there, on both engines; (e) a run that meets
an unexpected error keeps its log.
"""

from __future__ import annotations

import ctypes
import dataclasses
import difflib
from pathlib import Path

import numpy as np
import pytest
from errors_doc import RUNTIME, runtime_section, section_of
from runtime_error_cases import BACKENDS, CASES, CLOSURE, outcome

import coopgen
from coopgen import cooperative
from coopgen.backends.c import ERR_NO_CLOSURE, ERR_NOT_FINITE
from coopgen.contract import FUNCTIONS
from coopgen.errors import NO_CLOSURE, NOT_POSITIVE_DEFINITE, EvaluationError, InputError
from coopgen.paper.scenario import paper_controller
from coopgen.sim import SimulationDiverged, SimulationFailed, simulate
from coopgen.tasks import LinePath, QuinticTimeLaw, TrajectoryError, joint_reference

SENTINEL = 123.456
MODELS: dict[tuple[str, str], coopgen.Model] = {}


def model(system: str, backend: str = "casadi") -> coopgen.Model:
    key = (system, backend)
    if key not in MODELS:
        MODELS[key] = coopgen.load_model(system, backend=backend)
    return MODELS[key]


# --- (a) the table, on both backends ---------------------------------------------------------------
def test_the_table_has_enough_distinct_cases() -> None:
    assert len(CASES) >= 40
    assert len({c.id for c in CASES}) == len(CASES)
    assert len({(c.system, c.call) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_gets_the_same_one_line_error_on_both_backends(case) -> None:
    got = {backend: outcome(case, model(case.system, backend)) for backend in BACKENDS}
    for backend, exc in got.items():
        assert exc is not None, f"{case.id} on {backend}: accepted"
        assert type(exc) is case.error, f"{case.id} on {backend}: {type(exc).__name__}: {exc}"
        assert isinstance(exc, ValueError)
        text = str(exc)
        assert case.fragment in text, f"{case.id} on {backend}: {text}"
        assert "\n" not in text and len(text) < 400, text
    assert str(got["casadi"]) == str(got["c"])


def test_docs_errors_md_has_the_runtime_table() -> None:
    from errors_doc import DOCS

    current = section_of(DOCS.read_text(), RUNTIME)
    expected = runtime_section()
    if current != expected:  # python tests/errors_doc.py rewrites it
        diff = "\n".join(difflib.unified_diff(current.splitlines(), expected.splitlines(), lineterm=""))
        pytest.fail(
            f"docs/errors.md differs from runtime_error_cases.py; run python tests/errors_doc.py\n{diff}"
        )


# --- (b) the C API's codes ---------------------------------------------------------------------------
def _raw(m: coopgen.Model, name: str, *inputs: np.ndarray) -> tuple[int, np.ndarray]:
    """The C function of contract function ``name`` called directly; (code, its output)."""
    spec = FUNCTIONS[name]
    out = np.full(int(np.prod(spec_output_shape(m, name))), SENTINEL)
    fn = getattr(m.backend.lib, f"{m.backend.prefix}_{spec.c_name}")
    fn.restype = ctypes.c_int
    keep = [np.ascontiguousarray(a, dtype=float) for a in inputs]  # alive during the call
    args = [ctypes.c_void_p(a.ctypes.data) for a in keep]
    return fn(*args, ctypes.c_void_p(out.ctypes.data)), out


def spec_output_shape(m: coopgen.Model, name: str) -> tuple[int, ...]:
    from coopgen.contract import ARGS

    return ARGS[FUNCTIONS[name].outputs[0]].size(m.sizes)


@pytest.mark.parametrize(
    "name, inputs",
    [
        ("H", lambda q, qd, pi: (q, np.full_like(pi, 1e308))),
        ("inverse_dynamics", lambda q, qd, pi: (q, np.full(3, 1e160), qd, pi)),
        ("Y", lambda q, qd, pi: (q, np.full(3, 1e160), np.full(3, 1e160), qd)),
        ("forward_dynamics", lambda q, qd, pi: (q, np.full(3, 1e160), qd, pi)),
    ],
)
def test_huge_finite_inputs_return_not_finite_and_write_nothing(name, inputs) -> None:
    m = model("paper-arm", "c")
    q, qd, pi = np.array([0.3, -0.5, 0.7]), np.array([0.1, -0.2, 0.3]), m.param_sets["nominal"]
    code, out = _raw(m, name, *inputs(q, qd, pi))
    assert code == ERR_NOT_FINITE == -101
    assert np.all(out == SENTINEL)
    good, out = _raw(m, name, *[np.clip(a, -1, 1) for a in inputs(q, qd, pi)])
    assert good == 0 and not np.any(out == SENTINEL)
    for backend in BACKENDS:  # and the Model says so on both backends, naming the function
        with pytest.raises(EvaluationError, match=rf"^{name}: the result is not finite at q in") as info:
            getattr(model("paper-arm", backend), name)(*inputs(q, qd, pi)[: len(FUNCTIONS[name].inputs)])
        assert info.value.reason == "the result is not finite"


def test_facing_outside_its_workspace_returns_no_closure_and_writes_nothing() -> None:
    m = model("facing", "c")
    far, zero, pi = np.array([0.0, 1.5, 0.0]), np.zeros(3), m.param_sets["nominal"]
    assert cooperative.closure_residual(m, far) > 0.1  # independent of the C: arm B cannot reach
    calls = {
        "H": (far, pi),
        "C": (far, zero, pi),
        "G": (far, pi),
        "Y": (far, zero, zero, zero),
        "inverse_dynamics": (far, zero, zero, pi),
        "forward_dynamics": (far, zero, zero, pi),
    }
    for name, args in calls.items():
        code, out = _raw(m, name, *args)
        assert code == ERR_NO_CLOSURE == -102, name
        assert np.all(out == SENTINEL), name
        inside, _ = _raw(m, name, m.q_nominal, *args[1:])
        assert inside == 0, name
    with pytest.raises(
        EvaluationError, match=r"^H: q is outside the closed chain's workspace .*\(C error -102\)$"
    ) as info:
        m.backend.call("H", far, pi)  # below the Model's own check: the C's code, as a reason
    assert info.value.reason == NO_CLOSURE and "(C error -102)" in str(info.value)


def test_ik_refuses_a_start_outside_its_domain_and_accepts_one_at_its_edge() -> None:
    from coopgen.ik import START_LIMIT

    m = model("paper-arm")
    p = [0.4, 0.0, 0.3]
    with pytest.raises(InputError, match="a starting guess must lie within"):
        m.ik(p, q0=[1e16] * 3)
    q = m.ik(p, q0=[START_LIMIT] * 3)
    assert np.allclose(m.tool_position(q), p, atol=1e-10)


# --- (c) forward dynamics and positive definiteness --------------------------------------------------
def test_forward_dynamics_refuses_exactly_the_parameters_whose_h_is_not_positive_definite() -> None:
    rng = np.random.default_rng(11)
    q, qd, tau = np.array([0.3, -0.5, 0.7]), np.array([0.1, -0.2, 0.3]), np.array([1.0, -2.0, 0.5])
    nominal = model("paper-arm").param_sets["nominal"]
    seen = {True: 0, False: 0}
    for _ in range(60):
        pi = nominal * rng.uniform(0.2, 2.0, nominal.size) * np.where(rng.random(nominal.size) < 0.15, -1, 1)
        H = model("paper-arm").H(q, pi)
        definite = bool(np.linalg.eigvalsh(H).min() > 0)
        seen[definite] += 1
        for backend in BACKENDS:
            m = model("paper-arm", backend)
            if definite:
                qdd = m.forward_dynamics(q, qd, tau, pi)
                assert np.allclose(H @ qdd, tau - m.C(q, qd, pi) @ qd - m.G(q, pi), rtol=1e-9, atol=1e-9)
            else:
                with pytest.raises(
                    EvaluationError, match=r"^forward_dynamics: H\(q\) is not positive"
                ) as info:
                    m.forward_dynamics(q, qd, tau, pi)
                assert info.value.reason == NOT_POSITIVE_DEFINITE
    assert seen[True] >= 5 and seen[False] >= 5, seen  # both kinds were tried


# --- (d) closed chains --------------------------------------------------------------------------------
def test_the_planner_refuses_a_path_that_leaves_the_closed_chain_before_any_run() -> None:
    m = model("facing")
    p0 = m.tool_position(m.q_nominal).ravel()
    path = LinePath(p0, p0 + [0.0, 0.4, 0.0])
    times = np.linspace(0.0, 2.0, 401)
    with pytest.raises(
        TrajectoryError, match=r"leaves the closed chain's workspace at t = \d\.\d{4} s, p = \("
    ) as info:
        joint_reference(m, path, times)
    err = info.value
    k = int(np.flatnonzero(times == err.t)[0])
    s_k = QuinticTimeLaw().evaluate([times[k]])[0]
    assert np.allclose(err.point, path.evaluate(s_k)[0][0], rtol=0, atol=1e-12)
    # Every sample before it is inside: the same path up to the previous sample is accepted.
    ref = joint_reference(m, path, times[:k])
    assert np.all(cooperative.closure_residuals(m, ref.q) <= cooperative.RESIDUAL_TOL)
    # Independent of the planner: arm A's IK at points on both sides of y = 0.3 and 0.35 (a scan
    # of the workspace) puts arm B within reach at 0.3 and out of it at 0.35.
    assert cooperative.closure_residual(m, m.ik(p0 + [0.0, 0.30, 0.0])) <= cooperative.RESIDUAL_TOL
    assert cooperative.closure_residual(m, m.ik(p0 + [0.0, 0.35, 0.0])) > 0.1
    assert 0.30 < err.point[1] < 0.35


def _runaway(m: coopgen.Model):
    """A weak controller and a kick: the state leaves the closed chain's workspace within 0.5 s."""
    ctrl = dataclasses.replace(paper_controller(m, "computed_torque", "line"), lam=[1.0] * 3, kd=[0.1] * 3)
    path = LinePath([0.5, -0.1, 0.55], [0.5, 0.1, 0.65])
    return path, ctrl


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_run_whose_state_leaves_the_closed_chain_stops_there_on_both_engines(backend) -> None:
    m = model("facing", backend)
    path, ctrl = _runaway(m)
    stops = {}
    for engine in ("casadi", "python"):
        with pytest.raises(
            SimulationDiverged, match=r"stopped at t = \d\.\d{4} s: the closed chain lost a contact at q = \["
        ) as info:
            simulate(m, path, ctrl, duration=0.5, dt=1e-3, error_bound=np.inf, engine=engine, qd0=[6.0, 0, 0])
        log = info.value.log
        residual = cooperative.closure_residuals(m, log.q)
        assert np.all(residual <= cooperative.RESIDUAL_TOL), engine  # every logged state is inside
        assert 0.05 < info.value.t < 0.5 and len(log.t) == round(info.value.t / 1e-3)
        stops[engine] = info.value.t
    assert stops["casadi"] == pytest.approx(stops["python"])
    # Without the kick the same run completes: the stop is the contact, not the controller.
    assert len(simulate(m, path, ctrl, duration=0.5, dt=1e-3, error_bound=np.inf).t) == 501


def test_a_start_outside_the_closed_chain_is_refused() -> None:
    m = model("facing")
    path, ctrl = _runaway(m)
    with pytest.raises(EvaluationError, match=f"simulate: q0 = \\[0.0, 1.5, 0.0\\] is {CLOSURE}"):
        simulate(m, path, ctrl, duration=0.1, dt=1e-3, q0=[0.0, 1.5, 0.0])


# --- (e) a run that fails keeps its log ------------------------------------------------------------------
@pytest.mark.parametrize("engine", ["casadi", "python"])
def test_an_unexpected_error_mid_run_keeps_the_steps_before_it(engine) -> None:
    m = model("paper-arm")
    calls = []

    def progress(fraction: float) -> None:
        calls.append(fraction)
        if fraction > 0.3:
            raise RuntimeError("injected fault")

    path = LinePath([0.4, -0.1, 0.5], [0.4, 0.1, 0.5])
    with pytest.raises(
        SimulationFailed, match=r"simulation failed at t = 0\.\d{4} s: RuntimeError: injected"
    ) as info:
        simulate(
            m,
            path,
            paper_controller(m, "adaptive", "line"),
            duration=1.0,
            dt=1e-4,
            progress=progress,
            engine=engine,
        )
    err = info.value
    assert isinstance(err.__cause__, RuntimeError) and str(err.__cause__) == "injected fault"
    log = err.log
    assert len(log.t) == len(log.q) == len(log.tau) == len(log.V) > 0
    assert np.all(np.isfinite(log.q)) and log.t[-1] < err.t <= 0.5
    assert log.message == str(err)


def test_wrong_types_are_input_errors_not_type_errors(tmp_path: Path) -> None:
    m = model("paper-arm")
    path = LinePath([0.4, -0.1, 0.5], [0.4, 0.1, 0.5])
    ctrl = paper_controller(m, "adaptive", "line")
    for kwargs in ({"duration": "3"}, {"engine": ["casadi"]}, {"error_bound": "0.5"}, {"progress": 3},
                   {"disturbances": {"friction_percent": 3}}, {"q0": "zero"}, {"law": 2.0}):  # fmt: skip
        with pytest.raises(InputError):
            simulate(m, path, ctrl, dt=1e-3, **kwargs)
    with pytest.raises(InputError, match="model: expected a coopgen Model"):
        simulate("paper-arm", path, ctrl)
    with pytest.raises(InputError, match="controller: expected"):
        simulate(m, path, "adaptive")
