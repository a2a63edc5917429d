"""Closed-loop simulation of a generated system under any controller of ``coopgen.control``.

The plant is the model itself with "true" parameters (a parameter set name or a vector), with the
optional disturbances of Section VII (``coopgen.sim.setup``). Integration is fixed-step RK4 on
x = (q, q', x_ctrl), where x_ctrl is the controller's own state (the estimates of the adaptive law;
with a projection box they are put back in it after each step, where the projected flow would have
stopped them). The control is either continuous (evaluated at every RK4 stage) or sampled at
``control_rate`` Hz with a zero-order hold of the torque and of the state's rate, as an embedded
controller would run. The log also holds every arm's joint torques for a cooperative system
(Model.distribute's split).

Two engines give the same numbers (tested): ``"casadi"`` composes controller, plant and state flow
from the generated Functions into one RK4 step (``casadi_engine``), and ``"python"`` is the plain
reference loop over numpy calls (``python_engine``). A state that turns non-finite or an error
beyond ``error_bound`` stops the run with :class:`SimulationDiverged`, which carries the log up to
the last good step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import as_vector
from ..control import Controller
from ..errors import InputError
from ..tasks.joint_paths import JointPath, joint_path_reference
from ..tasks.limits import check_joint_limits
from ..tasks.paths import QuinticTimeLaw, ToolPath
from ..tasks.planner import plan_reference
from ..tasks.pose import PosePath
from ..tasks.reference import JointReference
from .casadi_engine import run_casadi
from .log import Array, SimulationDiverged, SimulationLog
from .python_engine import run_python
from .setup import Disturbances, RunSetup, setup_run

if TYPE_CHECKING:
    from ..model import Model

Path = ToolPath | PosePath | JointPath | JointReference
ERROR_BOUND = 0.5  # rad: the paper's errors are fractions of a degree; half a radian is a failure
ENGINES = {"casadi": run_casadi, "python": run_python}


def reference_times(duration: float, dt: float) -> tuple[int, Array]:
    """(number of steps N, the RK4 grid t_j = j dt / 2, j = 0..2N)."""
    if not (np.isfinite(dt) and np.isfinite(duration) and dt > 0 and duration > 0):
        raise InputError(f"dt, duration: expected positive finite seconds, got {dt!r}, {duration!r}")
    steps = int(round(duration / dt))
    if abs(steps * dt - duration) > 1e-9 * duration or steps < 1:
        raise InputError(f"duration: {duration!r} s is not a whole number of steps dt = {dt!r} s")
    return steps, np.arange(2 * steps + 1) * (dt / 2)


def _hold(control_rate: float | None, dt: float) -> int:
    if control_rate is None:
        return 1
    rate = float(control_rate)
    if not (np.isfinite(rate) and rate > 0):
        raise InputError(f"control_rate: expected a positive rate in Hz, got {control_rate!r}")
    period = 1.0 / rate
    hold = int(round(period / dt))
    if hold < 1 or abs(hold * dt - period) > 1e-9 * period:
        raise InputError(f"control_rate: {control_rate!r} Hz is not a whole number of steps dt = {dt!r} s")
    return hold


def _first_bad(n: int, bound: float) -> Callable[[Array, Array], tuple[int, str] | None]:
    """Index and reason of the first row of states that is non-finite or out of the error bound."""

    def find(X: Array, q_des: Array) -> tuple[int, str] | None:
        finite = np.all(np.isfinite(X), axis=1)
        with np.errstate(invalid="ignore"):
            err = np.abs(q_des - X[:, :n])
            over = np.any(err > bound, axis=1)
        bad = ~finite | over
        if not np.any(bad):
            return None
        k = int(np.argmax(bad))
        if not finite[k]:
            return k, "the state became non-finite"
        j = int(np.argmax(err[k]))
        return k, f"|e_{j + 1}| = {err[k, j]:.3g} rad exceeds the error bound {bound:g} rad"

    return find


def _reference(model: Model, path: Path, grid: Array, law: QuinticTimeLaw | None):
    if isinstance(path, JointReference):
        if len(path.t) != len(grid) or not np.allclose(path.t, grid, rtol=0, atol=1e-12):
            raise InputError("path: the JointReference is not on this run's grid (see reference_times)")
        ref, name = path, "reference"
    elif isinstance(path, JointPath):
        ref, name = joint_path_reference(model, path, grid), path.name
    else:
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
    engine: str = "casadi",
    progress: Callable[[float], None] | None = None,
    q0: ArrayLike | None = None,
    qd0: ArrayLike | None = None,
    saturate: bool = False,
) -> SimulationLog:
    """Run ``controller`` on ``model`` along ``path`` for ``duration`` seconds and return the log.
    ``path``: a tool path (position, :class:`~coopgen.tasks.PosePath` for the pose), a
    :class:`~coopgen.tasks.JointPath`, or a :class:`JointReference` computed on
    :func:`reference_times` (e.g. by :func:`~coopgen.tasks.plan_reference`); the reference is
    checked against the joint limits before the run. ``saturate``: clip the applied torque to the
    joints' effort limits (the log keeps the commanded torque and counts where the clip acted).

    ``plant``: the true parameters (set name or vector; default the paper's table2, or the nominal
    set of a system without it). ``regressor``: the controller's Y, a
    CasADi Function (q, qd, v, a) -> n x p; by default the model's own. ``q0``, ``qd0``: initial
    state (default: on the reference, at rest). Raises :class:`SimulationDiverged` (with the log
    so far) when the state becomes non-finite or some |e_i| exceeds ``error_bound`` rad."""
    if engine not in ENGINES:
        raise InputError(f"engine {engine!r}: expected one of {', '.join(ENGINES)}")
    if not error_bound > 0:  # inf is allowed: no bound
        raise InputError(f"error_bound: expected a positive angle in rad (or inf), got {error_bound!r}")
    n = model.n
    dist = disturbances or Disturbances()
    if plant is None:
        plant = "table2" if "table2" in model.param_sets else "nominal"
    s = setup_run(model, controller, plant, dist, regressor, saturate)
    steps, grid = reference_times(duration, dt)
    hold = _hold(control_rate, dt)
    ref, path_name = _reference(model, path, grid, law)
    d = np.zeros((len(grid), n))
    if dist.torque is not None:
        d = np.asarray(dist.torque(grid), dtype=float).reshape(len(grid), n)
        if not np.all(np.isfinite(d)):
            raise InputError("disturbances.torque: the disturbance torque is not finite on the run's grid")
    x0 = np.concatenate(
        [
            ref.q[0] if q0 is None else as_vector(q0, n, "q0"),
            np.zeros(n) if qd0 is None else as_vector(qd0, n, "qd0"),
            s.ctrl.initial_state(),
        ]
    )
    R = np.hstack([ref.q, ref.qd, ref.qdd])
    X, tau, V, signals, bad = ENGINES[engine](
        s, dt, steps, R, d, hold, x0, _first_bad(n, error_bound), progress
    )
    return _log(s, path_name, dt, grid[::2], ref, X, tau, V, signals, bad)


def _log(
    s: RunSetup, path_name: str, dt: float, t: Array, ref: JointReference, X: Array, tau: Array,
    V: Array, signals: list[Array], bad: tuple[int, str] | None,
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
        q_des=ref.q[::2][:k],
        qd_des=ref.qd[::2][:k],
        qdd_des=ref.qdd[::2][:k],
        tau=tau,
        V=V,
        signals=named,
    )
    log.tau_arms = _distribute(model, log)
    if s.effort is not None:
        log.saturated = np.abs(tau) > s.effort
    if bad is not None:
        stop_t = bad[0] * dt
        log.message = f"{model.name}/{ctrl.name}: simulation stopped at t = {stop_t:.4f} s: {bad[1]}"
        raise SimulationDiverged(log.message, stop_t, log)
    return log


def _distribute(model: Model, log: SimulationLog) -> Array | None:
    """Per-arm joint torques (arm 1's joints, then arm 2's, ...) of a cooperative system: the split
    of Model.distribute, P = W (W^T W)^-1 tau with q_i' = W_i q', evaluated for all steps at once."""
    if not model.is_cooperative or len(log.t) == 0:
        return None
    steps, n = len(log.t), model.n
    W = np.asarray(model.backend.casadi_function("constraint_map").map(steps)(log.q.T).full())
    W = W.reshape(W.shape[0], steps, n).transpose(1, 0, 2)  # (steps, sum of arm joints, n)
    WtW = np.einsum("kij,kil->kjl", W, W)
    return np.einsum("kij,kj->ki", W, np.linalg.solve(WtW, log.tau[:, :, None])[:, :, 0])


__all__ = ["Disturbances", "SimulationDiverged", "SimulationLog", "reference_times", "simulate"]
