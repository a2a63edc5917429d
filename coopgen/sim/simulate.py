"""Closed-loop simulation of a generated system under any controller of ``coopgen.control``.

The plant is the model itself with "true" parameters (a parameter set name or a vector), with the
optional disturbances of Section VII (``coopgen.sim.setup``). Integration is fixed-step RK4 on
x = (q, q', x_ctrl), where x_ctrl is the controller's own state (the estimates of the adaptive law;
with a projection box they are put back in it after each step, where the projected flow would have
stopped them). The control is either continuous (evaluated at every RK4 stage) or sampled at
``control_rate`` Hz with a zero-order hold of the torque and of the state's rate, as an embedded
controller would run. The log also holds every arm's joint torques for a cooperative system
(Model.distribute's split).

Three engines give the same numbers (tested): ``"c"`` is the system's generated C simulator, the
whole run in one call (``c_engine``; a model on the CasADi backend compiles its system's C once),
``"casadi"`` composes controller, plant and state flow from the generated Functions into one RK4
step (``casadi_engine``), and ``"python"`` is the plain reference loop over numpy calls
(``python_engine``). ``"auto"`` (the default) is the C unless the run needs what only CasADi has (a
regressor given as a CasADi Function) or there is no C compiler. A state that turns non-finite or an
error beyond ``error_bound`` stops the run with :class:`SimulationDiverged`, which carries the log
up to the last good step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import cooperative
from ..arrays import as_scalar, as_vector, show
from ..control import Controller
from ..errors import CELL_REFUSAL, InputError
from ..model import Model
from ..tasks.joint_paths import JointPath, joint_path_reference
from ..tasks.limits import check_joint_limits
from ..tasks.paths import QuinticTimeLaw, ToolPath
from ..tasks.planner import plan_reference
from ..tasks.pose import PosePath
from ..tasks.reference import JointReference, check_workspace
from . import c_engine
from .casadi_engine import run_casadi
from .log import Array, SimulationDiverged, SimulationFailed, SimulationLog, Stop
from .python_engine import run_python
from .setup import Disturbances, RunSetup, setup_run

Path = ToolPath | PosePath | JointPath | JointReference
ERROR_BOUND = 0.5  # rad: the paper's errors are fractions of a degree; half a radian is a failure
ENGINES = {"c": c_engine.run_c, "casadi": run_casadi, "python": run_python}
MAX_STEPS = 1_000_000  # the log keeps every step: a million of them is about half a gigabyte


def reference_times(duration: float, dt: float) -> tuple[int, Array]:
    """(number of steps N, the RK4 grid t_j = j dt / 2, j = 0..2N)."""
    dt_s, duration_s = as_scalar(dt, "dt"), as_scalar(duration, "duration")
    if not (dt_s > 0 and duration_s > 0):
        raise InputError(f"dt, duration: expected positive finite seconds, got {dt!r}, {duration!r}")
    steps = int(round(duration_s / dt_s))
    if steps > MAX_STEPS:
        raise InputError(
            f"duration / dt: {duration!r} s / {dt!r} s is {steps} steps, more than {MAX_STEPS} in one run "
            "(the log keeps every step): take a larger dt or a shorter duration"
        )
    if abs(steps * dt_s - duration_s) > 1e-9 * duration_s or steps < 1:
        raise InputError(f"duration: {duration!r} s is not a whole number of steps dt = {dt!r} s")
    return steps, np.arange(2 * steps + 1) * (dt_s / 2)


def _hold(control_rate: float | None, dt: float) -> int:
    """Steps per control sample (a zero-order hold; 1 at control_rate = 1/dt, the control once per
    step), or 0 for no sampling: the control at every RK4 stage."""
    if control_rate is None:
        return 0
    rate = as_scalar(control_rate, "control_rate")
    if not rate > 0:
        raise InputError(f"control_rate: expected a positive rate in Hz, got {control_rate!r}")
    period = 1.0 / rate
    hold = int(round(period / dt))
    if hold < 1 or abs(hold * dt - period) > 1e-9 * period:
        raise InputError(f"control_rate: {control_rate!r} Hz is not a whole number of steps dt = {dt!r} s")
    return hold


def _engine(engine: str, s: RunSetup) -> str:
    """The engine that runs ``s``: ``engine``, or for "auto" the C when it can."""
    if engine not in ENGINES and engine != "auto":
        raise InputError(f"engine {engine!r}: expected one of auto, {', '.join(ENGINES)}")
    if engine in ("auto", "c"):
        why = c_engine.unavailable(s)
        if why is None:
            return "c"
        if engine == "c":
            raise InputError(f"engine 'c': {why}")
        return "casadi"
    return engine


def _first_bad(model: Model, bound: float) -> Callable[[Array, Array], tuple[int, str] | None]:
    """Index and reason of the first row of states that is non-finite, out of the error bound, or
    (for a closed chain whose followers are solved numerically) where a following arm lost its
    contact."""
    n = model.n
    closed = cooperative.has_closure_check(model)

    def find(X: Array, q_des: Array) -> tuple[int, str] | None:
        finite = np.all(np.isfinite(X), axis=1)
        with np.errstate(invalid="ignore"):
            err = np.abs(q_des - X[:, :n])
            over = np.any(err > bound, axis=1)
            residual = cooperative.closure_residuals(model, X[:, :n]) if closed else np.zeros(len(X))
            lost = ~(residual <= cooperative.RESIDUAL_TOL)
        bad = ~finite | over | lost
        if not np.any(bad):
            return None
        k = int(np.argmax(bad))
        if not finite[k]:
            return k, "the state became non-finite"
        if lost[k]:
            q = np.round(X[k, :n], 4).tolist()
            return k, f"the closed chain lost a contact at q = {q} rad (contact residual {residual[k]:.3g} m)"
        j = int(np.argmax(err[k]))
        return k, f"|e_{j + 1}| = {err[k, j]:.3g} rad exceeds the error bound {bound:g} rad"

    return find


def _reference(model: Model, path: Path, grid: Array, law: QuinticTimeLaw | None):
    if isinstance(path, JointReference):
        if len(path.t) != len(grid) or not np.allclose(path.t, grid, rtol=0, atol=1e-12):
            raise InputError("path: the JointReference is not on this run's grid (see reference_times)")
        check_workspace(model, path, "reference")
        ref, name = path, "reference"
    elif isinstance(path, JointPath):
        ref, name = joint_path_reference(model, path, grid), path.name
    else:
        if not isinstance(path, PosePath) and (
            not callable(getattr(path, "evaluate", None)) or not isinstance(getattr(path, "name", None), str)
        ):
            raise InputError(
                "path: expected a ToolPath (LinePath, SemicirclePath, ...), a PosePath, a JointPath or a "
                f"JointReference, got {show(path)}"
            )
        if law is not None and not isinstance(law, QuinticTimeLaw):
            raise InputError(f"law: expected a QuinticTimeLaw, got {show(law)}")
        ref, name = plan_reference(model, path, grid, law), path.name
    check_joint_limits(model, ref, name)
    return ref, name


def simulate(
    model: Model,
    path: Path,
    controller: Controller,
    plant: str | ArrayLike | None = None,
    duration: float = 3.0,
    dt: float = 1e-4,
    law: QuinticTimeLaw | None = None,
    control_rate: float | None = None,
    disturbances: Disturbances | None = None,
    regressor: Any = None,
    error_bound: float = ERROR_BOUND,
    engine: str = "auto",
    progress: Callable[[float], None] | None = None,
    q0: ArrayLike | None = None,
    qd0: ArrayLike | None = None,
    decimation: int = 1,
    arm_torques: bool = True,
    saturate: bool = False,
) -> SimulationLog:
    """Run ``controller`` on ``model`` along ``path`` for ``duration`` seconds and return the log.
    ``path``: a tool path (position, :class:`~coopgen.tasks.PosePath` for the pose), a
    :class:`~coopgen.tasks.JointPath`, or a :class:`JointReference` computed on
    :func:`reference_times` (e.g. by :func:`~coopgen.tasks.plan_reference`); the reference is
    checked against the joint limits before the run. ``saturate``: clip the applied torque to the
    joints' effort limits (the log keeps the commanded torque and counts where the clip acted).

    ``plant``: the true parameters (set name or vector; default the paper's table2, or the nominal
    set of a system without it). ``regressor``: the controller's Y, the name of a system function
    with Y's signature (``"Y"``, the default, or ``"printed_Y"``) or a CasADi Function
    (q, qd, v, a) -> n x p. ``q0``, ``qd0``: initial state (default: on the reference, at rest).
    ``engine``: "auto" (the generated C's whole-run simulator where it can run this setup, else
    "casadi"), "c", "casadi" or "python". ``decimation``: the log keeps every decimation-th step
    (1: all). ``arm_torques``: fill ``log.tau_arms`` for a cooperative system (False: leave it
    None, which saves a third of a short run's time when only the figures are wanted). Raises
    :class:`SimulationDiverged` (with the log so far) when the state becomes non-finite or some
    |e_i| exceeds ``error_bound`` rad."""
    if not isinstance(engine, str) or (engine not in ENGINES and engine != "auto"):
        raise InputError(f"engine {show(engine)}: expected one of auto, {', '.join(ENGINES)}")
    if getattr(model, "kind", None) == "cell":
        raise InputError(f"model: {CELL_REFUSAL.format(name=getattr(model, 'name', '?'))}")
    if not isinstance(model, Model):
        raise InputError(f"model: expected a coopgen Model (coopgen.load_model), got {show(model)}")
    bound = _error_bound(error_bound)
    if progress is not None and not callable(progress):
        raise InputError(f"progress: expected a callable of the fraction done, got {show(progress)}")
    n = model.n
    dist = Disturbances() if disturbances is None else disturbances
    if plant is None:
        plant = "table2" if "table2" in model.param_sets else "nominal"
    s = setup_run(model, controller, plant, dist, regressor, bound, decimation, saturate)
    engine = _engine(engine, s)
    steps, grid = reference_times(duration, dt)
    step = float(dt)  # checked by reference_times
    hold = _hold(control_rate, step)
    ref, path_name = _reference(model, path, grid, law)
    d = np.zeros((len(grid), n)) if dist.torque is None else _torque(dist.torque, grid, n)
    start = ref.q[0] if q0 is None else as_vector(q0, n, "q0")
    if q0 is not None and cooperative.has_closure_check(model):
        cooperative.check_closure(model, start, "simulate", "q0")
    x0 = np.concatenate(
        [start, np.zeros(n) if qd0 is None else as_vector(qd0, n, "qd0"), s.ctrl.initial_state()]
    )
    R = ref.stacked
    X, tau, V, signals, bad = ENGINES[engine](
        s, step, steps, R, d, hold, x0, _first_bad(model, bound), progress
    )
    k = s.decimation
    if engine != "c" and k > 1:  # the C logs every k-th step itself
        X, tau, V, signals = X[::k], tau[::k], V[::k], [sg[::k] for sg in signals]
    return _log(s, path_name, step, grid[::2][::k], ref, X, tau, V, signals, bad, arm_torques)


def _error_bound(value: Any) -> float:
    """The error bound in rad: a positive number, or inf for none."""
    if isinstance(value, float | int) and not isinstance(value, bool) and value == np.inf:
        return np.inf
    bound = as_scalar(value, "error_bound")
    if not bound > 0:
        raise InputError(f"error_bound: expected a positive angle in rad (or inf), got {value!r}")
    return bound


def _torque(torque: Callable[[Array], Array], grid: Array, n: int) -> Array:
    """The disturbance torque on the run's grid, (len(grid), n), checked."""
    if not callable(torque):
        raise InputError(f"disturbances.torque: expected a function of the times, got {show(torque)}")
    values = torque(grid)
    d = np.asarray(values)
    if d.dtype.kind not in "iuf" or d.size != len(grid) * n:
        raise InputError(
            f"disturbances.torque: expected {len(grid)} x {n} numbers (times x joints), got {show(values)}"
        )
    d = d.astype(float).reshape(len(grid), n)
    if not np.all(np.isfinite(d)):
        raise InputError("disturbances.torque: the disturbance torque is not finite on the run's grid")
    return d


def _log(
    s: RunSetup, path_name: str, dt: float, t: Array, ref: JointReference, X: Array, tau: Array,
    V: Array, signals: list[Array], bad: Stop | None, arm_torques: bool = True,
) -> SimulationLog:  # fmt: skip
    model, ctrl, n = s.model, s.ctrl, s.model.n
    k = len(X)
    named = {sig.name: values for sig, values in zip(ctrl.signals, signals)}
    if ctrl.state is not None:
        named[ctrl.state.name] = X[:, 2 * n :]
    log = SimulationLog(
        system=model.name,
        controller=ctrl.name,
        path=path_name,
        dt=dt,
        t=t[:k],
        q=X[:, :n],
        qd=X[:, n : 2 * n],
        q_des=ref.q[::2][:: s.decimation][:k],
        qd_des=ref.qd[::2][:: s.decimation][:k],
        qdd_des=ref.qdd[::2][:: s.decimation][:k],
        tau=tau,
        V=V,
        signals=named,
    )
    log.tau_arms = _distribute(model, log) if arm_torques else None
    if s.effort is not None:
        log.saturated = np.abs(tau) > s.effort
    if bad is not None:
        stop_t = bad.index * dt
        if bad.error is not None:
            log.message = f"{model.name}/{ctrl.name}: simulation failed at t = {stop_t:.4f} s: {bad.reason}"
            raise SimulationFailed(log.message, stop_t, log) from bad.error
        log.message = f"{model.name}/{ctrl.name}: simulation stopped at t = {stop_t:.4f} s: {bad.reason}"
        raise SimulationDiverged(log.message, stop_t, log)
    return log


def _distribute(model: Model, log: SimulationLog) -> Array | None:
    """Per-arm joint torques (arm 1's joints, then arm 2's, ...) of a cooperative system: the split
    of Model.distribute, P = W (W^T W)^-1 tau with q_i' = W_i q', evaluated for all steps at once."""
    if not model.is_cooperative or len(log.t) == 0:
        return None
    steps = len(log.t)
    W = model.backend.call_stacked("constraint_map", steps, [log.q], [True])  # (steps, arm joints, n)
    WtW = np.matmul(W.transpose(0, 2, 1), W)
    return np.matmul(W, np.linalg.solve(WtW, log.tau[:, :, None]))[:, :, 0]


__all__ = ["Disturbances", "SimulationDiverged", "SimulationLog", "reference_times", "simulate"]
