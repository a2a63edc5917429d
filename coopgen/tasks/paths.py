"""Geometric paths of the tool point, p(s) for s in [0, 1], and the quintic time law s(t)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
DEFAULT_T = 2.0  # s, duration of the motion; the reference then holds


def as_point(x: ArrayLike, name: str) -> Array:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected a finite 3-vector (m), got {x!r}")
    return arr


# --- geometric paths -------------------------------------------------------------------------
class ToolPath(Protocol):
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
        object.__setattr__(self, "p1", as_point(self.p1, "p1"))
        object.__setattr__(self, "p2", as_point(self.p2, "p2"))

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
        p1, p2, up = as_point(self.p1, "p1"), as_point(self.p2, "p2"), as_point(self.up, "up")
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


# --- time law --------------------------------------------------------------------------------
@dataclass(frozen=True)
class QuinticTimeLaw:
    """s(t) = 10 tau^3 - 15 tau^4 + 6 tau^5 with tau = t / T, held at 1 after T (rest to rest:
    s' and s'' vanish at both ends)."""

    T: float = DEFAULT_T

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
