"""Task-space paths with a quintic time law, mapped to joint references by inverse kinematics.

A task is a geometric path p(s), s in [0, 1], of the tool point and a time law s(t). The joint
reference follows from the model: q_d by inverse kinematics (solved once at the start on the
model's preferred branch, then continued by Newton steps warm-started from the previous sample),
q_d' = J^-1 p', q_d'' = J^-1 (p'' - J' q_d'). Before any simulation runs, every sample is checked:
a tool point out of reach ("leaves the workspace") or a Jacobian with |det J| below a threshold
("passes a singularity") is a :class:`TrajectoryError` naming the time and the point.

The reference is computed on a given time grid (the simulator passes its RK4 grid including the
half steps), in one CasADi call for the whole grid, so that a 3 s run at dt = 1e-4 costs well
under a second.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from .model import Model

Array = NDArray[np.float64]

# The scenario of the paper (paper-notes): tool point of arm 1 in its base frame, metres.
PAPER_P1 = (0.40, -0.30, 0.30)
PAPER_P2 = (0.40, 0.30, 0.60)
PAPER_T = 2.0  # s, duration of the motion; the reference then holds
SINGULAR_TOL = 1e-3  # m^3: |det J| of the 3 x 3 tool Jacobian below this counts as singular
IK_RESIDUAL_TOL = 1e-9  # m: a continued IK solution farther than this from p(t) is a failure
_NEWTON_STEPS = 5  # per sample: 2 reach rounding level on a smooth stretch, 5 follow a path up to the
# edge of the workspace, so that the first failing sample is the first one out of reach
_FUNCTIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Model -> {name: ca.Function}


class TrajectoryError(ValueError):
    """A path that cannot be followed: ``t`` (s) and ``point`` (m) say where it fails."""

    def __init__(self, message: str, t: float, point: Array):
        super().__init__(message)
        self.t = t
        self.point = point


def _point(x: ArrayLike, name: str) -> Array:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected a finite 3-vector (m), got {x!r}")
    return arr


# --- geometric paths -------------------------------------------------------------------------
class Path(Protocol):
    name: str

    def evaluate(self, s: Array) -> tuple[Array, Array, Array]:
        """p(s), dp/ds, d2p/ds2 for an array of s in [0, 1]; each (len(s), 3)."""
        ...


@dataclass(frozen=True)
class LinePath:
    """Straight line p(s) = p1 + s (p2 - p1)."""

    p1: Array
    p2: Array
    name: str = "line"

    def __post_init__(self) -> None:
        object.__setattr__(self, "p1", _point(self.p1, "p1"))
        object.__setattr__(self, "p2", _point(self.p2, "p2"))

    def evaluate(self, s: Array) -> tuple[Array, Array, Array]:
        s = np.asarray(s, dtype=float)[:, None]
        d = self.p2 - self.p1
        return self.p1 + s * d, np.broadcast_to(d, (len(s), 3)).copy(), np.zeros((len(s), 3))


@dataclass(frozen=True)
class SemicirclePath:
    """Half circle from p1 to p2 (paper-notes): centre c = (p1 + p2)/2, radius R = |p2 - p1|/2,
    e1 = (p2 - p1)/(2R), e2 = the unit part of ``up`` normal to e1;
    p(s) = c - R cos(pi s) e1 + R sin(pi s) e2, so it bulges towards ``up``."""

    p1: Array
    p2: Array
    up: Array = (0.0, 0.0, 1.0)  # type: ignore[assignment]
    name: str = "semicircle"

    def __post_init__(self) -> None:
        p1, p2, up = _point(self.p1, "p1"), _point(self.p2, "p2"), _point(self.up, "up")
        object.__setattr__(self, "p1", p1)
        object.__setattr__(self, "p2", p2)
        object.__setattr__(self, "up", up)
        if np.linalg.norm(p2 - p1) < 1e-9:
            raise ValueError(f"p2: the semicircle needs two distinct end points, got p1 = p2 = {p1.tolist()}")
        e1 = (p2 - p1) / np.linalg.norm(p2 - p1)
        normal = up - (up @ e1) * e1
        if np.linalg.norm(normal) < 1e-9:
            raise ValueError(
                f"up: {up.tolist()} is parallel to p2 - p1; the plane of the semicircle is undefined"
            )

    @property
    def frame(self) -> tuple[Array, float, Array, Array]:
        """(centre, radius, e1, e2)."""
        c = (self.p1 + self.p2) / 2
        radius = float(np.linalg.norm(self.p2 - self.p1) / 2)
        e1 = (self.p2 - self.p1) / (2 * radius)
        e2 = self.up - (self.up @ e1) * e1
        return c, radius, e1, e2 / np.linalg.norm(e2)

    def evaluate(self, s: Array) -> tuple[Array, Array, Array]:
        c, r, e1, e2 = self.frame
        a = np.pi * np.asarray(s, dtype=float)[:, None]
        p = c - r * np.cos(a) * e1 + r * np.sin(a) * e2
        dp = np.pi * r * (np.sin(a) * e1 + np.cos(a) * e2)
        ddp = np.pi**2 * r * (np.cos(a) * e1 - np.sin(a) * e2)
        return p, dp, ddp


@dataclass(frozen=True)
class WaypointPath:
    """A smooth path through user-given waypoints: a natural cubic spline in the normalised
    chord length (s = 0 at the first waypoint, s = 1 at the last). It passes through every
    waypoint with continuous velocity and acceleration, so q_d'' stays continuous; with two
    waypoints it is the straight line."""

    points: Array
    name: str = "waypoints"

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2 or not np.all(np.isfinite(pts)):
            raise ValueError(
                f"waypoints: expected two or more finite 3-vectors (m), got shape {pts.shape}: {pts!r}"
            )
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(chords < 1e-9):
            k = int(np.argmin(chords))
            raise ValueError(f"waypoints: points {k} and {k + 1} coincide ({pts[k].tolist()})")
        object.__setattr__(self, "points", pts)

    def _spline(self) -> tuple[Array, Array]:
        """Knots u_k (normalised chord length) and the second derivatives M_k at the knots."""
        pts = self.points
        u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        u = u / u[-1]
        m = len(pts)
        second = np.zeros((m, 3))
        if m > 2:
            h = np.diff(u)
            # Natural end conditions (M_0 = M_{m-1} = 0); the interior rows are tridiagonal.
            A = np.zeros((m - 2, m - 2))
            rhs = np.zeros((m - 2, 3))
            for i in range(1, m - 1):
                A[i - 1, i - 1] = 2 * (h[i - 1] + h[i])
                if i > 1:
                    A[i - 1, i - 2] = h[i - 1]
                if i < m - 2:
                    A[i - 1, i] = h[i]
                rhs[i - 1] = 6 * ((pts[i + 1] - pts[i]) / h[i] - (pts[i] - pts[i - 1]) / h[i - 1])
            second[1:-1] = np.linalg.solve(A, rhs)
        return u, second

    def evaluate(self, s: Array) -> tuple[Array, Array, Array]:
        u, M = self._spline()
        pts = self.points
        s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
        k = np.clip(np.searchsorted(u, s, side="right") - 1, 0, len(u) - 2)
        h = (u[k + 1] - u[k])[:, None]
        a = (u[k + 1][:, None] - s[:, None]) / h
        b = (s[:, None] - u[k][:, None]) / h
        Mk, Mk1, Pk, Pk1 = M[k], M[k + 1], pts[k], pts[k + 1]
        p = a * Pk + b * Pk1 + ((a**3 - a) * Mk + (b**3 - b) * Mk1) * h**2 / 6
        dp = (Pk1 - Pk) / h + ((1 - 3 * a**2) * Mk + (3 * b**2 - 1) * Mk1) * h / 6
        ddp = a * Mk + b * Mk1
        return p, dp, ddp


def paper_path(name: str, p1: ArrayLike = PAPER_P1, p2: ArrayLike = PAPER_P2) -> Path:
    """The paper's two tasks between position 1 and position 2: ``"line"`` or ``"semicircle"``."""
    if name == "line":
        return LinePath(np.asarray(p1, float), np.asarray(p2, float))
    if name == "semicircle":
        return SemicirclePath(np.asarray(p1, float), np.asarray(p2, float))
    raise ValueError(f"path {name!r}: expected 'line' or 'semicircle' (or give waypoints)")


# --- time law --------------------------------------------------------------------------------
@dataclass(frozen=True)
class QuinticTimeLaw:
    """s(t) = 10 tau^3 - 15 tau^4 + 6 tau^5 with tau = t / T, held at 1 after T (rest to rest:
    s' and s'' vanish at both ends)."""

    T: float = PAPER_T

    def __post_init__(self) -> None:
        if not (np.isfinite(self.T) and self.T > 0):
            raise ValueError(f"T: expected a positive duration in seconds, got {self.T!r}")

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """s, ds/dt, d2s/dt2 at the times ``t``."""
        tau = np.clip(np.asarray(t, dtype=float) / self.T, 0.0, 1.0)
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2 / self.T
        dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / self.T**2
        return s, ds, dds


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
    det_j: Array  # (m,) det of the tool Jacobian at q


def _start(model: Model, p: Array) -> Array:
    """The model's preferred IK solution at the path's first point (a full seed search, so it is
    remembered per model and point)."""
    cache = _FUNCTIONS.setdefault(model, {}).setdefault("ik_start", {})
    key = tuple(np.round(p, 15))
    if key not in cache:
        cache[key] = model.ik(p)
    return cache[key].copy()


def _kinematics(model: Model, name: str) -> ca.Function:
    """A generated kinematics Function to compose the planner from. A C-backed model has no
    CasADi graphs of its own; it plans on the saved Functions of the same system, which its
    tests hold equal to the C."""
    if hasattr(model.backend, "function"):
        return model.backend.function(name)
    return ca.Function.load(str(model.folder / f"{name}.casadi"))


def _continuation(model: Model) -> ca.Function:
    """(q_prev, p) -> q: a few Newton steps on tool(q) = p from the previous sample's solution."""
    cache = _FUNCTIONS.setdefault(model, {})
    if "ik_step" in cache:
        return cache["ik_step"]
    fk, jac = _kinematics(model, "tool_position"), _kinematics(model, "tool_jacobian")
    q0, p = ca.SX.sym("q_prev", model.n), ca.SX.sym("p", 3)
    q = q0
    for _ in range(_NEWTON_STEPS):
        q = q + ca.solve(jac(q), p - fk(q))
    fn = ca.Function("ik_step", [q0, p], [q])
    cache["ik_step"] = fn
    return fn


def _differential(model: Model) -> ca.Function:
    """(q, p, p', p'') -> (q', q'', det J, |tool(q) - p|)."""
    cache = _FUNCTIONS.setdefault(model, {})
    if "ik_rates" in cache:
        return cache["ik_rates"]
    fk, jac = _kinematics(model, "tool_position"), _kinematics(model, "tool_jacobian")
    jdot = _kinematics(model, "tool_jdot_qd")
    q, p, dp, ddp = (ca.SX.sym(s, k) for s, k in (("q", model.n), ("p", 3), ("dp", 3), ("ddp", 3)))
    J = jac(q)
    qd = ca.solve(J, dp)
    qdd = ca.solve(J, ddp - jdot(q, qd))
    fn = ca.Function("ik_rates", [q, p, dp, ddp], [qd, qdd, ca.det(J), ca.norm_2(fk(q) - p)])
    cache["ik_rates"] = fn
    return fn


def joint_reference(
    model: Model,
    path: Path,
    times: ArrayLike,
    law: QuinticTimeLaw | None = None,
    singular_tol: float = SINGULAR_TOL,
) -> JointReference:
    """q_d, q_d', q_d'' of ``path`` under the time law ``law`` (quintic, T = 2 s by default) at
    the increasing ``times``. Raises :class:`TrajectoryError` at the first sample that is out of
    reach or where |det J| < ``singular_tol``."""
    if model.n != 3:
        raise ValueError(
            f"model {model.name!r}: task-space paths need 3 joints for a 3-D tool point, not {model.n}"
        )
    law = law or QuinticTimeLaw()
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ValueError(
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

    m = len(t)
    q = np.asarray(_continuation(model).mapaccum("ik_path", m)(q_start, p.T).full()).T
    q[0] = q_start
    rates = _differential(model).map(m)
    qd, qdd, det, residual = (np.asarray(x.full()) for x in rates(q.T, p.T, dp.T, ddp.T))
    qd, qdd, det, residual = qd.T, qdd.T, det.ravel(), residual.ravel()

    bad_reach = ~np.isfinite(residual) | (residual > IK_RESIDUAL_TOL)
    bad_det = ~np.isfinite(det) | (np.abs(det) < singular_tol)
    if np.any(bad_reach | bad_det):
        _reject(model, path, t, p, det, bad_reach, bad_det, singular_tol)
    return JointReference(t=t, p=p, dp=dp, ddp=ddp, q=q, qd=qd, qdd=qdd, det_j=det)


def _fmt(p: Array) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in p) + ") m"


def _unreachable(model: Model, p: Array) -> str | None:
    """The IK's message if ``p`` is out of reach, else None."""
    try:
        model.ik(p)
    except ValueError as exc:
        return str(exc)
    return None


def _reject(
    model: Model, path: Path, t: Array, p: Array, det: Array, bad_reach: Array, bad_det: Array, tol: float
) -> None:
    """Raise the TrajectoryError for the first failing sample."""
    k = int(np.argmax(bad_reach | bad_det))
    name = path.name
    if bad_reach[k]:
        why = _unreachable(model, p[k])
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
        if _unreachable(model, p[j]) is not None:
            msg += f"; it then leaves the workspace at t = {t[j]:.4f} s, p = {_fmt(p[j])}"
    raise TrajectoryError(msg, float(t[k]), p[k])
