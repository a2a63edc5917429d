"""Joint references from task-space paths: q_d by inverse kinematics (solved once at the start on
the model's preferred branch, then continued by Newton steps warm-started from the previous sample),
q_d' = J^-1 p', q_d'' = J^-1 (p'' - J' q_d'). Before any simulation runs, every sample is checked: a
tool point out of reach ("leaves the workspace"), a Jacobian with |det J| below a threshold
("passes a singularity") or, for a closed chain, a configuration where a following arm cannot keep
its contact ("leaves the closed chain's workspace") is a :class:`TrajectoryError` naming the time
and the point.

The reference is computed on a given time grid (the simulator passes its RK4 grid including the
half steps), in one CasADi call for the whole grid, so that a 3 s run at dt = 1e-4 costs well
under a second.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import cooperative
from ..arrays import as_vector
from ..backends.casadi import evaluate_columns
from ..errors import InputError
from .paths import QuinticTimeLaw, ToolPath

if TYPE_CHECKING:
    from ..model import Model

Array = NDArray[np.float64]


DET_J_MIN = 1e-3  # m^3: |det J| of the 3 x 3 tool Jacobian below this counts as singular


IK_RESIDUAL_TOL = 1e-9  # m: a continued IK solution farther than this from p(t) is a failure


_SMOOTH_STEPS = 2  # Newton steps per sample tried first: enough on a smooth stretch
_NEWTON_STEPS = 5  # per sample: 2 reach rounding level on a smooth stretch, 5 follow a path up to the


# edge of the workspace, so that the first failing sample is the first one out of reach
_FUNCTIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Model -> {name: ca.Function}


class TrajectoryError(InputError):
    """A path that cannot be followed: ``t`` (s) and ``point`` (m) say where it fails."""

    def __init__(self, message: str, t: float, point: Array):
        super().__init__(message)
        self.t = t
        self.point = point


# --- joint reference -------------------------------------------------------------------------
@dataclass
class JointReference:
    """Samples of the task and of the joint reference on a time grid."""

    t: Array  # (m,)
    p: Array  # (m, 3) tool point, m
    dp: Array  # (m, 3) m/s
    ddp: Array  # (m, 3) m/s^2
    q: Array  # (m, n) rad
    qd: Array  # (m, n) rad/s
    qdd: Array  # (m, n) rad/s^2
    det_j: Array  # (m,) det of the tool Jacobian at q (NaN where J is not square: n != 3)

    @cached_property
    def stacked(self) -> Array:
        """(q_d, q_d', q_d'') side by side, (m, 3n): what the simulators read (made once)."""
        return np.hstack([self.q, self.qd, self.qdd])


def _start(model: Model, p: Array) -> Array:
    """The model's preferred IK solution at the path's first point (a full seed search, so it is
    remembered per model and point)."""
    cache = _FUNCTIONS.setdefault(model, {}).setdefault("ik_start", {})
    key = tuple(np.round(p, 15))
    if key not in cache:
        cache[key] = model.ik(p)
    return cache[key].copy()


def _continuation(model: Model, steps: int) -> ca.Function:
    """(q_prev, p) -> q: ``steps`` Newton steps on tool(q) = p from the previous sample's solution."""
    cache = _FUNCTIONS.setdefault(model, {})
    key = f"ik_step_{steps}"
    if key in cache:
        return cache[key]
    fk, jac = (
        model.backend.casadi_function("tool_position"),
        model.backend.casadi_function("tool_point_jacobian"),
    )
    q0, p = ca.SX.sym("q_prev", model.n), ca.SX.sym("p", 3)
    q = q0
    for _ in range(steps):
        q = q + ca.solve(jac(q), p - fk(q))
    fn = ca.Function("ik_step", [q0, p], [q])
    cache[key] = fn
    return fn


def _joints(model: Model, q_start: Array, p: Array, dp: Array, ddp: Array) -> tuple[Array, ...]:
    """(q, q', q'', det J, residual) at every sample, computed at the distinct samples only (a
    path that holds its end point repeats one sample, and so its solution): first with
    _SMOOTH_STEPS Newton steps per sample, and where some sample then misses the path again with
    _NEWTON_STEPS."""
    new = np.ones(len(p), dtype=bool)
    new[1:] = np.any((p[1:] != p[:-1]) | (dp[1:] != dp[:-1]) | (ddp[1:] != ddp[:-1]), axis=1)
    first, run = np.flatnonzero(new), np.cumsum(new) - 1  # sample -> its distinct sample
    samples = [p[first], dp[first], ddp[first]]
    for steps in (_SMOOTH_STEPS, _NEWTON_STEPS):
        path = _continuation(model, steps).mapaccum("ik_path", len(first))
        (q,) = evaluate_columns(path, [q_start, samples[0]])
        q[0] = q_start
        qd, qdd, det, residual = evaluate_columns(_differential(model).map(len(first)), [q, *samples])
        if np.all(residual <= IK_RESIDUAL_TOL):
            break
    return q[run], qd[run], qdd[run], det.ravel()[run], residual.ravel()[run]


def _differential(model: Model) -> ca.Function:
    """(q, p, p', p'') -> (q', q'', det J, |tool(q) - p|)."""
    cache = _FUNCTIONS.setdefault(model, {})
    if "ik_rates" in cache:
        return cache["ik_rates"]
    fk, jac = (
        model.backend.casadi_function("tool_position"),
        model.backend.casadi_function("tool_point_jacobian"),
    )
    jdot = model.backend.casadi_function("tool_point_jdot_qd")
    q, p, dp, ddp = (ca.SX.sym(s, k) for s, k in (("q", model.n), ("p", 3), ("dp", 3), ("ddp", 3)))
    J = jac(q)
    qd = ca.solve(J, dp)
    qdd = ca.solve(J, ddp - jdot(q, qd))
    fn = ca.Function("ik_rates", [q, p, dp, ddp], [qd, qdd, ca.det(J), ca.norm_2(fk(q) - p)])
    cache["ik_rates"] = fn
    return fn


def joint_reference(
    model: Model,
    path: ToolPath,
    times: ArrayLike,
    law: QuinticTimeLaw | None = None,
    singular_tol: float = DET_J_MIN,
) -> JointReference:
    """q_d, q_d', q_d'' of ``path`` under the time law ``law`` (quintic, T = 2 s by default) at
    the increasing ``times``. Raises :class:`TrajectoryError` at the first sample that is out of
    reach or where |det J| < ``singular_tol``."""
    if model.n != 3:
        raise InputError(
            f"model {model.name!r}: task-space paths need 3 joints for a 3-D tool point, not {model.n}"
        )
    law = law or QuinticTimeLaw()
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise InputError(
            f"times: expected a non-empty increasing array of finite seconds, got shape {t.shape}"
        )
    s, ds, dds = law.evaluate(t)
    ps, dps, ddps = path.evaluate(s)
    p = ps
    dp = dps * ds[:, None]
    ddp = ddps * ds[:, None] ** 2 + dps * dds[:, None]

    try:
        q_start = _start(model, p[0])
    except ValueError as exc:
        raise TrajectoryError(
            f"path {path.name!r} starts out of the workspace at t = {t[0]:.4f} s, p = {_fmt(p[0])}: {exc}",
            float(t[0]),
            p[0],
        ) from None

    q, qd, qdd, det, residual = _joints(model, q_start, p, dp, ddp)

    bad_reach = ~np.isfinite(residual) | (residual > IK_RESIDUAL_TOL)
    bad_det = ~np.isfinite(det) | (np.abs(det) < singular_tol)
    if np.any(bad_reach | bad_det):
        _reject(model, path, t, p, det, bad_reach, bad_det, singular_tol)
    ref = JointReference(t=t, p=p, dp=dp, ddp=ddp, q=q, qd=qd, qdd=qdd, det_j=det)
    check_workspace(model, ref, repr(path.name))
    return ref


def joint_line_reference(
    model: Model, q_start: ArrayLike, q_end: ArrayLike, times: ArrayLike, law: QuinticTimeLaw | None = None
) -> JointReference:
    """The straight joint-space move from ``q_start`` to ``q_end`` under ``law`` at ``times`` (the
    task of a chain with no 3-D tool path), with the tool point it makes; checked like a path."""
    law = law or QuinticTimeLaw()
    qa, qb = as_vector(q_start, model.n, "q_start"), as_vector(q_end, model.n, "q_end")
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise InputError(
            f"times: expected a non-empty increasing array of finite seconds, got shape {t.shape}"
        )
    s, ds, dds = law.evaluate(t)
    q = qa + s[:, None] * (qb - qa)
    qd, qdd = ds[:, None] * (qb - qa), dds[:, None] * (qb - qa)
    m = len(t)
    fk, jac = (model.backend.casadi_function(f).map(m) for f in ("tool_position", "tool_point_jacobian"))
    jdot = model.backend.casadi_function("tool_point_jdot_qd").map(m)
    p = np.asarray(fk(q.T).full()).T
    J = np.asarray(jac(q.T).full()).reshape(3, m, model.n).transpose(1, 0, 2)
    dp = np.einsum("kij,kj->ki", J, qd)
    ddp = np.einsum("kij,kj->ki", J, qdd) + np.asarray(jdot(q.T, qd.T).full()).T
    det = np.linalg.det(J) if model.n == 3 else np.full(m, np.nan)
    ref = JointReference(t=t, p=p, dp=dp, ddp=ddp, q=q, qd=qd, qdd=qdd, det_j=det)
    check_workspace(model, ref, "joint-space line")
    return ref


def check_workspace(model: Model, ref: JointReference, name: str) -> None:
    """For a closed chain whose following arms are solved numerically: raise
    :class:`TrajectoryError` at the first sample of ``ref`` where one of them cannot keep its
    contact, so that no run starts on a path the system cannot follow."""
    if not cooperative.has_closure_check(model):
        return
    residual = cooperative.closure_residuals(model, ref.q)
    lost = ~(residual <= cooperative.RESIDUAL_TOL)
    if np.any(lost):
        k = int(np.argmax(lost))
        raise TrajectoryError(
            f"path {name} leaves the closed chain's workspace at t = {ref.t[k]:.4f} s, p = {_fmt(ref.p[k])}: "
            f"a following arm cannot keep its contact at q = {np.round(ref.q[k], 4).tolist()} rad "
            f"(contact residual {residual[k]:.3g} m)",
            float(ref.t[k]),
            ref.p[k],
        )


def _fmt(p: Array) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in p) + ") m"


def unreachable_reason(model: Model, p: Array) -> str | None:
    """The IK's message if ``p`` is out of reach, else None."""
    try:
        model.ik(p)
    except ValueError as exc:
        return str(exc)
    return None


def _reject(
    model: Model, path: ToolPath, t: Array, p: Array, det: Array, bad_reach: Array, bad_det: Array, tol: float
) -> None:
    """Raise the TrajectoryError for the first failing sample."""
    k = int(np.argmax(bad_reach | bad_det))
    name = path.name
    if bad_reach[k]:
        why = unreachable_reason(model, p[k])
        if why is not None:
            msg = f"path {name!r} leaves the workspace at t = {t[k]:.4f} s, p = {_fmt(p[k])}: {why}"
        else:
            msg = (
                f"path {name!r}: the inverse kinematics loses the path at t = {t[k]:.4f} s, p = {_fmt(p[k])} "
                f"(a jump between solution branches, as near a singularity)"
            )
        raise TrajectoryError(msg, float(t[k]), p[k])
    msg = (
        f"path {name!r} passes a singularity at t = {t[k]:.4f} s, p = {_fmt(p[k])}: "
        f"|det J| = {abs(det[k]):.3g} < {tol:g}"
    )
    later = np.flatnonzero(bad_reach[k:])
    if len(later):
        j = k + int(later[0])
        if unreachable_reason(model, p[j]) is not None:
            msg += f"; it then leaves the workspace at t = {t[j]:.4f} s, p = {_fmt(p[j])}"
    raise TrajectoryError(msg, float(t[k]), p[k])
