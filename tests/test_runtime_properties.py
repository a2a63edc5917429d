"""Property-based: whatever is passed to a Model method or to ``simulate`` (right and wrong shapes,
NaN and infinities, huge values, wrong types, lists of strings, nested lists), the only outcomes are
a finite result of the contract's shape, the same on both backends, or an ``InputError`` /
``EvaluationError`` (``ValueError`` subclasses) with a one-line message, the same on both backends
for inputs of moderate size. Never another exception, never a non-finite number returned.

Where the inputs hold huge numbers (beyond 1e100) the two backends may round an overflow
differently (a term 0 * inf is NaN in one order of operations and 0 in another), so only the
kinds of outcome are checked there, not their agreement.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import coopgen
from coopgen.errors import EvaluationError, InputError
from coopgen.paper.scenario import paper_controller
from coopgen.sim import Disturbances, SimulationDiverged, SimulationLog, simulate
from coopgen.tasks import LinePath

BACKENDS = ("casadi", "c")
HUGE = 1e100
QUICK = settings(max_examples=40, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
MODELS = {(s, b): coopgen.load_model(s, backend=b) for s in ("paper-arm", "facing") for b in BACKENDS}


# --- strategies ----------------------------------------------------------------------------------------
def floats(limit: float | None = None) -> st.SearchStrategy[float]:
    if limit is not None:
        return st.floats(-limit, limit, allow_nan=False, allow_infinity=False)
    return st.floats(allow_nan=True, allow_infinity=True, width=64)


def junk(n: int) -> st.SearchStrategy[Any]:
    """What a careless caller passes for a vector of n numbers."""
    return st.one_of(
        hnp.arrays(np.float64, st.integers(0, 6).filter(lambda k: k != n), elements=floats(10.0)),
        hnp.arrays(np.float64, (n,), elements=floats()),  # NaN, inf, huge
        hnp.arrays(np.float64, st.sampled_from([(n, n), (1, n), (n, 1), (), (2, n)]), elements=floats(10.0)),
        st.lists(st.text(max_size=4), min_size=n, max_size=n),
        st.lists(st.lists(floats(10.0), max_size=3), min_size=1, max_size=n),
        st.lists(st.booleans(), min_size=n, max_size=n),
        st.lists(st.integers(-(10**30), 10**30), min_size=n, max_size=n),
        st.lists(st.complex_numbers(max_magnitude=10), min_size=n, max_size=n),
        st.none(),
        st.text(max_size=8),
        st.dictionaries(st.text(max_size=2), floats(1.0), max_size=2),
        st.just(object()),
    )


def vector(n: int, scale: float = 2.0) -> st.SearchStrategy[Any]:
    """Mostly a good vector (lists and arrays), sometimes huge entries, sometimes junk."""
    good = st.lists(floats(scale), min_size=n, max_size=n)
    huge = st.lists(st.one_of(floats(scale), st.floats(-1e300, 1e300)), min_size=n, max_size=n)
    return st.one_of(good, good.map(np.array), huge, junk(n))


def parameters(model: coopgen.Model) -> st.SearchStrategy[Any]:
    nominal = model.param_sets["nominal"]
    scaled = st.lists(st.floats(0.5, 1.5), min_size=nominal.size, max_size=nominal.size)
    return st.one_of(
        st.none(), scaled.map(lambda f: nominal * np.array(f)), vector(nominal.size, 5.0), junk(nominal.size)
    )


# --- the judge -----------------------------------------------------------------------------------------
def outcome(call: Callable[[coopgen.Model], Any], model: coopgen.Model) -> Any:
    """The result, or the refusal; anything else fails the test."""
    try:
        out = call(model)
    except (InputError, EvaluationError) as exc:
        text = str(exc)
        assert text and "\n" not in text, repr(text)
        return exc
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"{type(exc).__name__} (not an InputError or EvaluationError): {exc}")
    arrays = out if isinstance(out, (list, tuple)) else [out]
    for a in arrays:
        assert isinstance(a, np.ndarray) and a.dtype == np.float64, type(a)
        assert np.all(np.isfinite(a)), f"a non-finite result was returned: {a}"
    return arrays


def _huge(args: tuple) -> bool:
    for a in args:
        try:
            arr = np.asarray(a, dtype=float)
        except (TypeError, ValueError, OverflowError):
            continue
        finite = arr[np.isfinite(arr)]
        if finite.size and np.max(np.abs(finite)) > HUGE:
            return True
    return False


def magnitude(x: Any) -> float:
    """The largest finite |entry| of ``x`` up to HUGE (beyond it the comparison is skipped), 0
    when it holds none or is not numbers."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError):
        return 0.0
    finite = np.abs(arr[np.isfinite(arr)])
    return min(float(finite.max()), HUGE) if finite.size else 0.0


def _not_numbers(x: Any) -> bool:
    """Whether ``x`` holds anything but real numbers (a string, a bool, None, a complex, ...)."""
    if isinstance(x, np.ndarray):
        return x.dtype.kind not in "iuf"
    if isinstance(x, (list, tuple)):
        return any(_not_numbers(v) for v in x)
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        return True
    return isinstance(x, int) and abs(x) > 2**63  # beyond a machine integer: numpy makes it an object


def both_backends(
    system: str, name: str, *args: Any, checked: tuple = (), terms: float = 1.0, **kwargs: Any
) -> None:
    """``name(*args)`` on both backends; ``checked``: the arguments that must be real numbers (the
    others, such as a controller or a flag, are not inspected); ``terms``: the size of the largest
    term summed into a result, which bounds the round-off of a result that cancels to near zero."""
    results = [outcome(lambda m: getattr(m, name)(*args, **kwargs), MODELS[(system, b)]) for b in BACKENDS]
    refused = [isinstance(r, Exception) for r in results]
    if any(_not_numbers(a) for a in (checked or args) if a is not None):
        assert all(isinstance(r, InputError) for r in results), f"{name} accepted {args}: {results}"
    if _huge(args) or _huge(tuple(kwargs.values())):
        return
    assert refused[0] == refused[1], f"{name}: casadi {results[0]!r} vs c {results[1]!r}"
    if refused[0]:
        assert type(results[0]) is type(results[1]) and str(results[0]) == str(results[1])
        return
    for a, b in zip(*results):
        scale = max(1.0, float(np.max(np.abs(a))), terms)
        assert a.shape == b.shape and np.allclose(a, b, rtol=1e-9, atol=1e-9 * scale), name


# --- every Model method --------------------------------------------------------------------------------
ARM = MODELS[("paper-arm", "casadi")]
FACING = MODELS[("facing", "casadi")]


@QUICK
@given(q=vector(3, 4.0), pi=parameters(ARM), name=st.sampled_from(["H", "G"]))
def test_mass_matrix_and_gravity(q, pi, name) -> None:
    both_backends("paper-arm", name, q, pi)


@QUICK
@given(q=vector(3, 4.0), qd=vector(3, 10.0), pi=parameters(ARM))
def test_coriolis(q, qd, pi) -> None:
    both_backends("paper-arm", "C", q, qd, pi)


@QUICK
@given(q=vector(3, 4.0), qd=vector(3, 10.0), v=vector(3, 10.0), a=vector(3, 10.0))
def test_regressor(q, qd, v, a) -> None:
    both_backends("paper-arm", "Y", q, qd, v, a)


@QUICK
@given(
    q=vector(3, 4.0), qd=vector(3, 10.0), x=vector(3, 50.0), pi=parameters(ARM),
    name=st.sampled_from(["inverse_dynamics", "forward_dynamics"]),
)  # fmt: skip
def test_inverse_and_forward_dynamics(q, qd, x, pi, name) -> None:
    # The two backends sum in different orders: pi q'q' terms of 1e7 that cancel to 0 leave 1e-9.
    speed, force = magnitude(qd), magnitude(x)
    terms = magnitude(ARM.param_sets["nominal"] if pi is None else pi) * (speed**2 + force + 10.0)
    if name == "forward_dynamics":
        terms = speed**2 + 10.0  # q'' = H^-1 (tau - C q' - G): the velocity products, H divided out
    both_backends("paper-arm", name, q, qd, x, pi, terms=terms)


@QUICK
@given(
    q=vector(3, 4.0),
    qd=vector(3, 10.0),
    name=st.sampled_from(["tool_position", "tool_jacobian", "tool_jdot_qd"]),
)
def test_tool_kinematics(q, qd, name) -> None:
    args = (q,) if name != "tool_jdot_qd" else (q, qd)
    both_backends("paper-arm", name, *args)


@settings(max_examples=10, deadline=None, database=None)
@given(
    p=st.one_of(vector(3, 0.8), hnp.arrays(np.float64, (3,), elements=st.floats(-1.0, 1.0)), junk(3)),
    q0=st.one_of(st.none(), vector(3, 3.0), st.just([1e16] * 3)),
)
def test_inverse_kinematics(p, q0) -> None:
    for backend in BACKENDS:
        result = outcome(lambda m: m.ik(p, q0), MODELS[("paper-arm", backend)])
        if not isinstance(result, Exception):  # a solution is one: its tool point is p
            m = MODELS[("paper-arm", backend)]
            assert np.allclose(m.tool_position(result[0]).ravel(), np.asarray(p, dtype=float), atol=1e-9)


CONTROLLERS = {k: paper_controller(ARM, k, "line") for k in ("adaptive", "robust", "computed_torque")}


@QUICK
@given(
    kind=st.sampled_from(sorted(CONTROLLERS)), q=vector(3, 4.0), qd=vector(3, 10.0), ref=vector(3, 4.0),
    x=st.one_of(st.none(), vector(8, 2.0)),
)  # fmt: skip
def test_controller_steps(kind, q, qd, ref, x) -> None:
    both_backends(
        "paper-arm", "controller_step", CONTROLLERS[kind], q, qd, ref, qd, ref, x, checked=(q, qd, ref, x)
    )


@settings(QUICK, max_examples=80)
@given(
    dq=st.one_of(vector(3, 0.05), vector(3, 1.5)), qd=vector(3, 5.0), tau=vector(3, 50.0),
    squeeze=st.one_of(st.just(0.0), st.floats(-100, 100), st.floats(allow_nan=True), st.text(max_size=2)),
    name=st.sampled_from(["arm_configurations", "distribute", "H", "forward_dynamics"]),
)  # fmt: skip
def test_closed_chain_near_and_far_from_its_workspace(dq, qd, tau, squeeze, name) -> None:
    """facing: q near the nominal pose (mostly inside the workspace) or far from it."""
    try:
        q = FACING.q_nominal + np.asarray(dq, dtype=float)
    except (TypeError, ValueError):
        q = dq  # junk stays junk
    args = {"arm_configurations": (q,), "distribute": (q, qd, tau, squeeze), "H": (q,)}
    both_backends("facing", name, *args.get(name, (q, qd, tau)))


# --- simulate's arguments ------------------------------------------------------------------------------
PATH = LinePath([0.4, -0.1, 0.5], [0.4, 0.1, 0.5])
SCALAR = st.one_of(
    st.sampled_from([1e-3, 2e-3, 5e-3]), st.floats(allow_nan=True, allow_infinity=True), st.integers(-3, 3),
    st.text(max_size=3), st.none(), st.just([1e-3]),
)  # fmt: skip


@settings(max_examples=30, deadline=None, database=None)
@given(
    backend=st.sampled_from(BACKENDS), engine=st.sampled_from(["casadi", "casadi", "python", "rk45", 3]),
    kind=st.sampled_from(sorted(CONTROLLERS)), dt=SCALAR,
    duration=st.one_of(st.sampled_from([0.01, 0.02]), SCALAR),
    control_rate=st.one_of(st.none(), st.sampled_from([500.0, 333.0]), SCALAR),
    plant=st.one_of(st.sampled_from(["table2", "table9"]), parameters(ARM)),
    error_bound=st.one_of(st.just(0.5), st.just(float("inf")), SCALAR),
    q0=st.one_of(st.none(), vector(3, 1.0)), qd0=st.one_of(st.none(), vector(3, 5.0)),
    friction=st.one_of(st.just(0.0), st.floats(-10, 200), SCALAR), payload=st.one_of(st.just(0.0), SCALAR),
)  # fmt: skip
def test_simulate_arguments(backend, engine, kind, dt, duration, control_rate, plant, error_bound, q0, qd0,
                            friction, payload) -> None:  # fmt: skip
    model = MODELS[("paper-arm", backend)]
    try:
        disturbances = Disturbances(friction_percent=friction, payload_mass=payload)
        log = simulate(
            model, PATH, CONTROLLERS[kind], plant=plant, duration=duration, dt=dt, control_rate=control_rate,
            disturbances=disturbances, error_bound=error_bound, engine=engine, q0=q0, qd0=qd0,
        )  # fmt: skip
    except (InputError, EvaluationError) as exc:
        assert "\n" not in str(exc)
        return
    except SimulationDiverged as exc:  # a run that left its bounds: the log up to there, all finite
        log = exc.log
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"{type(exc).__name__}: {exc}")
    assert isinstance(log, SimulationLog)
    for field in ("t", "q", "qd", "tau", "V"):
        assert np.all(np.isfinite(getattr(log, field))), field
    assert len(log.t) == len(log.q) == len(log.tau) == len(log.V)
