"""Joint-space paths: quintic rest-to-rest segments between joint waypoints.

Between waypoint k and k + 1 the joints move along q(t) = q_k + s(tau) (q_{k+1} - q_k) with the
quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = (t - t_k) / (t_{k+1} - t_k): every segment
starts and ends at rest with zero acceleration, so q_d, q_d' and q_d'' are continuous throughout;
after the last waypoint the reference holds. The tool's path is whatever the forward kinematics
make of it (logged with the reference).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from .paths import QuinticTimeLaw
from .reference import JointReference

if TYPE_CHECKING:
    from ..model import Model

Array = NDArray[np.float64]


@dataclass(frozen=True)
class JointPath:
    """Waypoints (k >= 2 rows of n joint values, rad or m) reached at the increasing ``times``
    (s, the first 0); by default one segment of ``segment`` seconds per pair of waypoints."""

    points: Array
    times: Array | None = None
    segment: float = 2.0
    name: str = "joint"

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
            raise InputError(
                f"points: expected two or more rows of finite joint values, got shape {pts.shape}"
            )
        if self.times is None:
            if not (np.isfinite(self.segment) and self.segment > 0):
                raise InputError(f"segment: expected a positive duration in s, got {self.segment!r}")
            times = self.segment * np.arange(len(pts), dtype=float)
        else:
            times = np.asarray(self.times, dtype=float)
            if times.shape != (len(pts),) or not np.all(np.isfinite(times)):
                raise InputError(
                    f"times: expected {len(pts)} finite times (one per waypoint), got {self.times!r}"
                )
            if times[0] != 0 or np.any(np.diff(times) <= 0):
                raise InputError(f"times: expected 0 first and strictly increasing, got {times.tolist()}")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "times", times)

    @property
    def n(self) -> int:
        return self.points.shape[1]

    @property
    def duration(self) -> float:
        return float(self.times[-1])  # type: ignore[index]

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array]:
        """q, q', q'' at the times ``t`` (each (len(t), n))."""
        t = np.asarray(t, dtype=float)
        knots = self.times
        assert knots is not None
        k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
        span = knots[k + 1] - knots[k]
        s, ds, dds = QuinticTimeLaw(1.0).evaluate((t - knots[k]) / span)
        step = self.points[k + 1] - self.points[k]
        q = self.points[k] + s[:, None] * step
        return q, (ds / span)[:, None] * step, (dds / span**2)[:, None] * step


def joint_path_reference(model: Model, path: JointPath, times: ArrayLike) -> JointReference:
    """The reference of ``path`` at ``times``, with the tool point's position, velocity and
    acceleration that the joints give (``det_j``: NaN, a joint path inverts no Jacobian)."""
    if path.n != model.n:
        raise InputError(
            f"path {path.name!r}: waypoints have {path.n} joint values, {model.name!r} has {model.n}"
        )
    t = np.asarray(times, dtype=float)
    q, qd, qdd = path.evaluate(t)
    m = len(t)
    fk = model.backend.casadi_function("tool_position").map(m)
    jac = model.backend.casadi_function("tool_point_jacobian").map(m)
    jdot = model.backend.casadi_function("tool_point_jdot_qd").map(m)
    p = np.asarray(fk(q.T).full()).T
    J = np.asarray(jac(q.T).full()).reshape(3, m, model.n).transpose(1, 0, 2)
    dp = np.einsum("kij,kj->ki", J, qd)
    ddp = np.einsum("kij,kj->ki", J, qdd) + np.asarray(jdot(q.T, qd.T).full()).T
    return JointReference(t=t, p=p, dp=dp, ddp=ddp, q=q, qd=qd, qdd=qdd, det_j=np.full(m, np.nan))
