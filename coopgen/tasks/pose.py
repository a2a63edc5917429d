"""Tool pose paths: a position path p(s) with an orientation that turns at a constant axis,
R(s) = exp(s r) R_0 (r a rotation vector in base axes, R_0 the tool's orientation where the path
starts), both under one time law s(t).

With R = exp(s r) R_0 the angular velocity is w = r s' and its rate w' = r s'' (base axes), exactly:
the axis never changes, so the orientation moves along the shortest arc (a geodesic of SO(3)) from
R_0 to exp(r) R_0. ``rotation = None`` leaves the orientation free (a position task only).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from . import so3
from .paths import QuinticTimeLaw, ToolPath

Array = NDArray[np.float64]
MAX_TURN = np.pi - 1e-3  # rad: a turn of pi has two shortest arcs; the path must say which


@dataclass(frozen=True)
class TaskSamples:
    """The task at times t: tool point p, v, a (m, 3) and, for a pose task, R (m, 3, 3) and the
    angular velocity w and acceleration dw (m, 3), base axes."""

    t: Array
    p: Array
    v: Array
    a: Array
    R: Array | None = None
    w: Array | None = None
    dw: Array | None = None

    @property
    def has_orientation(self) -> bool:
        return self.R is not None


@dataclass(frozen=True)
class PosePath:
    """A tool path with an orientation: ``position`` (any ToolPath, base frame, metres) and
    ``rotation`` r (rad, base axes): the tool turns from its start orientation R_0 to
    exp(r) R_0. ``rotation = (0, 0, 0)`` holds the orientation; ``None`` leaves it free."""

    position: ToolPath
    rotation: Array | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if self.rotation is not None:
            r = np.asarray(self.rotation, dtype=float)
            if r.shape != (3,) or not np.all(np.isfinite(r)):
                raise InputError(f"rotation: expected a finite rotation vector (3 numbers, rad), got {r!r}")
            if np.linalg.norm(r) > MAX_TURN:
                raise InputError(
                    f"rotation: a turn of {np.linalg.norm(r):.4g} rad; at most {MAX_TURN:.4g} rad "
                    "(beyond half a turn the shortest arc is the other way round)"
                )
            object.__setattr__(self, "rotation", r)
        if not self.name:
            kind = "position" if self.rotation is None else "pose"
            object.__setattr__(self, "name", f"{self.position.name} {kind}")

    def samples(self, t: ArrayLike, law: QuinticTimeLaw, R0: ArrayLike | None = None) -> TaskSamples:
        """The task at times ``t`` under ``law``; ``R0`` (the start orientation) for a pose path."""
        t = np.asarray(t, dtype=float)
        s, ds, dds = law.evaluate(t)
        p, dp, ddp = self.position.evaluate(s)
        v = dp * ds[:, None]
        a = ddp * ds[:, None] ** 2 + dp * dds[:, None]
        if self.rotation is None:
            return TaskSamples(t, p, v, a)
        if R0 is None:
            raise InputError(f"path {self.name!r}: a pose path needs its start orientation R0")
        R0 = np.asarray(R0, dtype=float)
        r = self.rotation
        R = turns(r, s) @ R0
        return TaskSamples(t, p, v, a, R, ds[:, None] * r, dds[:, None] * r)


def turns(r: Array, s: Array) -> Array:
    """exp(s_k r) for every s_k at once (m, 3, 3): Rodrigues' formula about the one axis of r."""
    theta = float(np.linalg.norm(r))
    if theta < so3.SMALL_ANGLE:
        return np.stack([so3.exp(sk * r) for sk in np.atleast_1d(s)])
    K = so3.hat(r / theta)
    angle = np.asarray(s, dtype=float)[:, None, None] * theta
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def task_samples(
    path: ToolPath | PosePath, t: ArrayLike, law: QuinticTimeLaw, R0: ArrayLike | None
) -> TaskSamples:
    """The samples of a position path (a ToolPath) or of a pose path."""
    if isinstance(path, PosePath):
        return path.samples(t, law, R0)
    return PosePath(path).samples(t, law)
