"""Joint references for any arm: task-space position paths (3 rows of the tool Jacobian) and full
pose paths (6 rows, the orientation error on SO(3)), planned offline on the run's time grid.

The reference is the solution of the closed-loop inverse kinematics ODE

    q_d' = J# (x_d' + K e) + (I - J# J) k_0 (q_posture - q_d),

e = (p_d - p(q_d), the rotation error of R_d against R(q_d)), J# the damped least-squares inverse
J^T (J J^T + lambda^2 I)^-1 (or (J^T J + lambda^2 I)^-1 J^T for an arm with fewer joints than the
task has rows). The null-space term is the posture task that resolves a redundant arm's free
motion (a 7-DoF arm on a pose path, a 6-DoF arm on a position path); it vanishes when J is square.
lambda is zero away from singularities and grows smoothly as the manipulability mu = det(J J^T)
falls below ``mu_min``: lambda^2 = lambda_max^2 (1 - mu / mu_min)^2, the damping is reported.

q_d is integrated by RK4 between the grid's samples (the task evaluated at the midpoints too); q_d'
is the ODE's right-hand side at q_d, so it is the derivative of q_d; q_d'' its exact time derivative
(CasADi's forward mode along (q_d', the task's own rates)). Where the planned tool leaves the task
by more than ``tolerance`` (out of reach, or the damping took it off the path) the plan is refused
with the time and the point. All of it is one CasADi ``mapaccum`` and two ``map`` calls.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from . import so3
from .numerics import ldl_solve, quintic_hermite
from .paths import QuinticTimeLaw, ToolPath
from .pose import PosePath, TaskSamples, task_samples
from .reference import JointReference, TrajectoryError, joint_reference

if TYPE_CHECKING:
    from ..model import Model

Array = NDArray[np.float64]
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Model -> {key: ca.Function}
MU_SHIFT = 1e-12  # added to J J^T for its determinant alone, so that an exact singularity is no 0 / 0
PLAN_STEP = 1e-3  # s: the knots' spacing; the quintic interpolant between them is exact to ~1e-12 rad


@dataclass(frozen=True)
class PlannerOptions:
    """How the reference is planned; the defaults suit arms of a metre's reach."""

    gain: float = 50.0  # 1/s: K, the pull of the task error (drift of the integration only)
    posture_gain: float = 10.0  # 1/s: k_0 of the null-space posture task
    mu_min: float = 1e-6  # manipulability det(J J^T) below which the inverse is damped
    damping: float = 0.05  # lambda_max (m or rad)
    tolerance: float = 1e-4  # m, and rad for the orientation: the plan's largest allowed miss

    def __post_init__(self) -> None:
        for name in ("gain", "posture_gain", "mu_min", "damping", "tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value >= 0):
                raise InputError(f"{name}: expected a finite number >= 0, got {value!r}")


@dataclass
class TaskReference(JointReference):
    """A planned joint reference with the task it follows: R (m, 3, 3), angular velocity and
    acceleration (base axes; None for a position task), the manipulability mu = det(J J^T) in
    ``det_j``, the damping lambda per sample, and the notes of the plan (where it damped)."""

    R: Array | None = None
    w: Array | None = None
    dw: Array | None = None
    damping: Array = field(default_factory=lambda: np.zeros(0))
    miss: Array = field(default_factory=lambda: np.zeros(0))  # m: |p_d - p(q_d)|
    miss_angle: Array = field(default_factory=lambda: np.zeros(0))  # rad: angle of R_d against R(q_d)
    notes: list[str] = field(default_factory=list)

    @property
    def damped(self) -> Array:
        return self.damping > 0


def _row_count(path: ToolPath | PosePath) -> int:
    return 6 if isinstance(path, PosePath) and path.rotation is not None else 3


def _rates(model: Model, rows: int, opts: PlannerOptions) -> ca.Function:
    """(q, task, posture) -> (q', q'', mu, lambda); task = (p, R, v, w, a, dw), 24 numbers."""
    key = ("rates", rows, opts)
    cache = _CACHE.setdefault(model, {})
    if key in cache:
        return cache[key]
    n = model.n
    q, task, posture = ca.SX.sym("q", n), ca.SX.sym("task", 24), ca.SX.sym("posture", n)
    p_d, R_d = task[0:3], ca.reshape(task[3:12], 3, 3)
    v_d, w_d, a_d, dw_d = task[12:15], task[15:18], task[18:21], task[21:24]
    p, R = model.backend.casadi_function("tool_pose")(q)
    J = model.backend.casadi_function("tool_jacobian")(q)[:rows, :]
    err = p_d - p
    rate = v_d + opts.gain * err
    if rows == 6:
        err = ca.vertcat(err, so3.orientation_error(R_d, R))
        rate = ca.vertcat(rate, w_d + opts.gain * err[3:])
    wide = n >= rows
    gram = ca.mtimes(J, J.T) if wide else ca.mtimes(J.T, J)
    eye = ca.SX.eye(gram.shape[0])
    mu = ldl_solve(gram + MU_SHIFT * eye, ca.SX.zeros(gram.shape[0], 0))[1]
    lam2 = ca.if_else(mu < opts.mu_min, opts.damping**2 * (1 - mu / opts.mu_min) ** 2, 0)
    if wide:
        rhs = ca.horzcat(rate, J) if n > rows else rate
        solved = ldl_solve(gram + lam2 * eye, rhs)[0]
        qd = ca.mtimes(J.T, solved[:, 0])
        if n > rows:
            pinv_J = ca.mtimes(J.T, solved[:, 1:])
            qd += ca.mtimes(ca.SX.eye(n) - pinv_J, opts.posture_gain * (posture - q))
    else:
        qd = ldl_solve(gram + lam2 * eye, ca.mtimes(J.T, rate))[0]
    # d/dt of the task vector: R_d' = [w_d]x R_d.
    W = ca.vertcat(
        ca.horzcat(0, -w_d[2], w_d[1]), ca.horzcat(w_d[2], 0, -w_d[0]), ca.horzcat(-w_d[1], w_d[0], 0)
    )
    task_rate = ca.vertcat(v_d, ca.reshape(ca.mtimes(W, R_d), 9, 1), a_d, dw_d, ca.SX.zeros(6))
    qdd = ca.jtimes(qd, ca.vertcat(q, task), ca.vertcat(qd, task_rate))
    fn = ca.Function("planner_rates", [q, task, posture], [qd, qdd, mu, ca.sqrt(lam2)])
    cache[key] = fn
    return fn


def _rk4(model: Model, rows: int, opts: PlannerOptions) -> ca.Function:
    """(q_k, [task at t_k, midpoint, t_k+1], h, posture) -> q_k+1: one RK4 step of the ODE."""
    key = ("rk4", rows, opts)
    cache = _CACHE.setdefault(model, {})
    if key in cache:
        return cache[key]
    f = _rates(model, rows, opts)
    n = model.n
    q, tasks, h, posture = ca.SX.sym("q", n), ca.SX.sym("tasks", 72), ca.SX.sym("h"), ca.SX.sym("posture", n)
    t0, tm, t1 = tasks[0:24], tasks[24:48], tasks[48:72]
    k1 = f(q, t0, posture)[0]
    k2 = f(q + h / 2 * k1, tm, posture)[0]
    k3 = f(q + h / 2 * k2, tm, posture)[0]
    k4 = f(q + h * k3, t1, posture)[0]
    fn = ca.Function("planner_rk4", [q, tasks, h, posture], [q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    cache[key] = fn
    return fn


def _task_matrix(samples: TaskSamples) -> Array:
    """(m, 24) rows (p, R column-major, v, w, a, dw); zeros for a position task's orientation."""
    m = len(samples.t)
    if samples.R is None:
        R, w, dw = np.zeros((m, 3, 3)), np.zeros((m, 3)), np.zeros((m, 3))
    else:
        R, w, dw = samples.R, samples.w, samples.dw
    R_cols = R.transpose(0, 2, 1).reshape(m, 9)  # CasADi reshapes column by column
    return np.hstack([samples.p, R_cols, samples.v, w, samples.a, dw])


def start_configuration(model: Model, p: Array, seed: ArrayLike | None) -> Array:
    """The joints where the path starts: ``seed`` itself when it puts the tool at ``p``, else the
    inverse kinematics of ``p`` from ``seed`` (the model's preferred solution without one)."""
    q0 = None if seed is None else np.asarray(seed, dtype=float)
    if q0 is not None and np.linalg.norm(model.tool_position(q0) - p) < 1e-12:
        return q0
    return model.ik(p, q0)


def plan_reference(
    model: Model,
    path: ToolPath | PosePath,
    times: ArrayLike,
    law: QuinticTimeLaw | None = None,
    q_start: ArrayLike | None = None,
    posture: ArrayLike | None = None,
    options: PlannerOptions | None = None,
) -> JointReference:
    """The joint reference of a position path (a ToolPath) or a pose path on ``times``. A 3-joint
    arm's position path without ``q_start`` is planned as before (:func:`joint_reference`,
    inverse kinematics on the preferred branch); every other case by the damped CLIK above, from
    ``q_start`` (or the IK of the first point), with the posture task pulling towards ``posture``
    (default: the start). Raises :class:`TrajectoryError` where the plan misses the path."""
    law = law or QuinticTimeLaw()
    opts = options or PlannerOptions()
    rows = _row_count(path)
    if rows == 3 and model.n == 3 and q_start is None and posture is None and not isinstance(path, PosePath):
        return joint_reference(model, path, times, law)
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError(f"times: expected an increasing array of finite seconds, got shape {t.shape}")
    p_start = task_samples(path, t[:1], law, np.eye(3)).p[0]
    try:
        q0 = start_configuration(model, p_start, q_start)
    except ValueError as exc:
        raise TrajectoryError(
            f"path {path.name!r} starts out of the workspace at t = {t[0]:.4f} s, p = {_fmt(p_start)}: {exc}",
            float(t[0]),
            p_start,
        ) from None
    R0 = model.tool_pose(q0)[1]
    post = q0 if posture is None else np.asarray(posture, dtype=float)
    if post.shape != (model.n,) or not np.all(np.isfinite(post)):
        raise InputError(f"posture: expected {model.n} finite joint values, got {posture!r}")
    knots = np.linspace(t[0], t[-1], int(np.ceil((t[-1] - t[0]) / PLAN_STEP - 1e-9)) + 1)
    K = len(knots)
    X = _task_matrix(task_samples(path, np.concatenate([knots, (knots[:-1] + knots[1:]) / 2]), law, R0))
    Xk, Xm = X[:K], X[K:]
    fold = _rk4(model, rows, opts).mapaccum("planner_path", K - 1)
    posts = ca.repmat(ca.DM(post), 1, K)
    Q = fold(q0, np.hstack([Xk[:-1], Xm, Xk[1:]]).T, ca.DM(np.diff(knots)).T, posts[:, 1:])
    qk = np.vstack([q0, np.asarray(Q.full()).T])
    out = _rates(model, rows, opts).map(K)(qk.T, Xk.T, posts)
    qdk, qddk, mu, lam = (np.asarray(x.full()) for x in out)
    q, qd, qdd = quintic_hermite(knots, qk, qdk.T, qddk.T, t)
    fine = task_samples(path, t, law, R0)
    return _checked(model, path, fine, q, qd, qdd, knots, mu.ravel(), lam.ravel(), opts)


def _checked(
    model: Model, path: ToolPath | PosePath, fine: TaskSamples, q: Array, qd: Array, qdd: Array,
    knots: Array, mu_k: Array, lam_k: Array, opts: PlannerOptions,
) -> TaskReference:  # fmt: skip
    """The reference, refused at the first sample that misses the task by more than the tolerance;
    the manipulability and the damping of the knots are carried to the grid linearly."""
    t, m = fine.t, len(fine.t)
    mu, lam = np.interp(t, knots, mu_k), np.interp(t, knots, lam_k)
    pose = model.backend.casadi_function("tool_pose").map(m)
    p_out, R_out = pose(q.T)
    p = np.asarray(p_out.full()).T
    R = np.asarray(R_out.full()).reshape(3, m, 3).transpose(1, 0, 2)
    miss = np.linalg.norm(fine.p - p, axis=1)
    angle = np.zeros(m) if fine.R is None else so3.angle_between(fine.R, R)
    bad = ~np.isfinite(miss) | (miss > opts.tolerance) | ~np.isfinite(angle) | (angle > opts.tolerance)
    bad |= ~np.all(np.isfinite(qd), axis=1) | ~np.all(np.isfinite(qdd), axis=1)
    if np.any(bad):
        k = int(np.argmax(bad))
        why = (
            f"damped near a singularity (det(J J^T) = {mu[k]:.3g} < {opts.mu_min:g})"
            if lam[k] > 0
            else "out of reach"
        )
        raise TrajectoryError(
            f"path {path.name!r}: the arm cannot follow it at t = {t[k]:.4f} s, p = {_fmt(fine.p[k])}: "
            f"the planned tool misses it by {miss[k]:.3g} m and {np.degrees(angle[k]):.3g} deg ({why})",
            float(t[k]),
            fine.p[k],
        )
    notes = []
    if np.any(lam > 0):
        on = t[lam > 0]
        notes.append(
            f"path {path.name!r}: the inverse is damped near a singularity for t in "
            f"[{on[0]:.4f}, {on[-1]:.4f}] s "
            f"(det(J J^T) down to {mu.min():.3g} < {opts.mu_min:g}); the largest miss is "
            f"{miss.max():.3g} m, {np.degrees(angle.max()):.3g} deg"
        )
    return TaskReference(
        t=t, p=fine.p, dp=fine.v, ddp=fine.a, q=q, qd=qd, qdd=qdd, det_j=mu, R=fine.R, w=fine.w,
        dw=fine.dw, damping=lam, miss=miss, miss_angle=angle, notes=notes,
    )  # fmt: skip


def _fmt(p: Array) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in p) + ") m"
