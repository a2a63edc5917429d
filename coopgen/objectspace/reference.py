"""Pose references for a cell: a path of object poses through waypoints, each segment a straight
line in position and a turn about one fixed axis in orientation, timed by the quintic law
s(t) = 10 t^3 - 15 t^4 + 6 t^5 (so the reference starts and stops at rest), then held.

A segment from (p_a, R_a) to (p_b, R_b) with R_a^T R_b = exp(theta [k]) moves as
p(s) = p_a + s (p_b - p_a), R(s) = R_a exp(s theta [k]); its angular velocity in world axes is
u theta s' with u = R_a k (fixed during the segment), so w' = u theta s''. The postures are held at
the values given.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import axis_angle, quaternion_of

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Waypoint:
    """The pose (position, world <- object rotation) the object reaches ``duration`` s after the
    previous waypoint."""

    position: Array
    rotation: Array
    duration: float
    label: str = ""


def rotation_axis_angle(R: Array) -> tuple[Array, float]:
    """(unit axis, angle in [0, pi]) of a rotation matrix (any axis for the identity)."""
    angle = float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 1.0]), 0.0
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if np.linalg.norm(v) > 1e-6:
        return v / np.linalg.norm(v), angle
    # a half turn: the axis from the symmetric part
    k = np.sqrt(np.maximum((np.diag(R) + 1) / 2, 0))
    i = int(np.argmax(k))
    k[np.arange(3) != i] *= np.sign(R[i][np.arange(3) != i] + 1e-300)
    return k / np.linalg.norm(k), angle


def quintic(t: Array) -> tuple[Array, Array, Array]:
    """s, s', s'' of s(t) = 10 t^3 - 15 t^4 + 6 t^5 on [0, 1] (t already scaled)."""
    return (
        10 * t**3 - 15 * t**4 + 6 * t**5,
        30 * t**2 - 60 * t**3 + 30 * t**4,
        60 * t - 180 * t**2 + 120 * t**3,
    )


@dataclass(frozen=True)
class PosePath:
    """The object's poses from ``start`` through ``waypoints``."""

    start_position: Array
    start_rotation: Array
    waypoints: tuple[Waypoint, ...]
    name: str = "pose path"

    @property
    def duration(self) -> float:
        return float(sum(w.duration for w in self.waypoints))

    def evaluate(self, t: ArrayLike) -> tuple[Array, Array, Array, Array, Array, Array]:
        """(p, R, v, w, v', w') at the times t: (N, 3), (N, 3, 3), then (N, 3) each."""
        t = np.asarray(t, dtype=float)
        N = len(t)
        p, R = np.tile(self.start_position, (N, 1)), np.tile(self.start_rotation, (N, 1, 1))
        v, w, a, al = (np.zeros((N, 3)) for _ in range(4))
        t0, pa, Ra = 0.0, self.start_position, self.start_rotation
        for wp in self.waypoints:
            k, theta = rotation_axis_angle(Ra.T @ wp.rotation)
            u = Ra @ k
            inside = t >= t0
            if not inside.any():
                break
            tau = np.clip((t[inside] - t0) / wp.duration, 0.0, 1.0)
            s, sd, sdd = quintic(tau)  # past the segment's end: s = 1, s' = s'' = 0
            sd, sdd = sd[:, None] / wp.duration, sdd[:, None] / wp.duration**2
            d = wp.position - pa
            p[inside] = pa + s[:, None] * d
            R[inside] = np.array([Ra @ axis_angle(k, si * theta) for si in s])
            v[inside], a[inside] = sd * d, sdd * d
            w[inside], al[inside] = sd * theta * u, sdd * theta * u
            t0, pa, Ra = t0 + wp.duration, wp.position, wp.rotation
        return p, R, v, w, a, al


@dataclass(frozen=True)
class ObjectReference:
    """x_d, xi_d, xi_d' on a time grid (rows), the postures held."""

    t: Array
    x: Array
    xi: Array
    xidot: Array


def object_reference(path: PosePath, posture: Sequence[float], t: ArrayLike) -> ObjectReference:
    p, R, v, w, a, al = path.evaluate(t)
    posture = np.asarray(posture, dtype=float)
    N, k = len(p), len(posture)
    quats = np.array([quaternion_of(Ri) for Ri in R])
    # one hemisphere throughout: a quaternion's sign must not jump along the path
    for i in range(1, N):
        if quats[i] @ quats[i - 1] < 0:
            quats[i] = -quats[i]
    x = np.hstack([p, quats, np.tile(posture, (N, 1))])
    xi = np.hstack([v, w, np.zeros((N, k))])
    xidot = np.hstack([a, al, np.zeros((N, k))])
    return ObjectReference(np.asarray(t, dtype=float), x, xi, xidot)


def lift_turn_set_down(
    start: ArrayLike,
    rotation: ArrayLike | None = None,
    lift: float = 0.2,
    turn: float = np.pi / 2,
    times: tuple[float, float, float] = (2.0, 2.5, 2.0),
) -> PosePath:
    """Lift the object by ``lift`` m, turn it by ``turn`` rad about the vertical through its origin,
    set it down again: the demo's path."""
    p0 = np.asarray(start, dtype=float)
    R0 = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    up = p0 + np.array([0.0, 0.0, lift])
    turned = axis_angle(np.array([0.0, 0.0, 1.0]), turn) @ R0
    return PosePath(
        p0,
        R0,
        (
            Waypoint(up, R0, times[0], "lift"),
            Waypoint(up, turned, times[1], "turn"),
            Waypoint(p0, turned, times[2], "set down"),
        ),
        name="lift, turn, set down",
    )
