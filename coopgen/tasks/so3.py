"""Rotations on SO(3): the exponential and logarithm maps, the rotation angle between two frames,
and the orientation error the planner feeds back (numpy and CasADi).

Orientations are rotation matrices (base <- tool); angular velocities are in the base frame. No
Euler angles anywhere: errors are rotation vectors, log(R_d R^T), so they have no gimbal lock and
their norm is the angle between the frames.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
SMALL_ANGLE = 1e-6  # rad: below it exp and log use their Taylor series


def hat(w: ArrayLike) -> Array:
    """The skew matrix [w]x with [w]x v = w x v."""
    x, y, z = np.asarray(w, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def exp(w: ArrayLike) -> Array:
    """Rodrigues' formula: the rotation by |w| rad about w / |w|."""
    w = np.asarray(w, dtype=float)
    theta = float(np.linalg.norm(w))
    W = hat(w)
    if theta < SMALL_ANGLE:
        return np.eye(3) + W + 0.5 * W @ W
    return np.eye(3) + np.sin(theta) / theta * W + (1 - np.cos(theta)) / theta**2 * W @ W


def log(R: ArrayLike) -> Array:
    """The rotation vector w with exp(w) = R, |w| <= pi (at pi, one of the two opposite axes)."""
    R = np.asarray(R, dtype=float)
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    s = float(np.linalg.norm(skew))
    c = (np.trace(R) - 1) / 2
    theta = float(np.arctan2(s, c))
    if theta < SMALL_ANGLE:
        return skew * (1 + theta**2 / 6)
    if np.pi - theta > 1e-4:
        return skew * theta / s
    # Near pi sin(theta) vanishes: the axis is the dominant column of R + I (R = 2 u u^T - I at pi).
    B = (R + np.eye(3)) / 2
    k = int(np.argmax(np.diag(B)))
    axis = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
    if axis @ skew < 0:
        axis = -axis
    return axis * theta


def angle_between(Ra: ArrayLike, Rb: ArrayLike) -> float | Array:
    """The angle (rad) of the rotation from frame ``Rb`` to ``Ra``; stacks of frames give one angle
    per pair. atan2 of the sine and cosine keeps it accurate near 0 (arccos alone is not)."""
    A, B = np.asarray(Ra, dtype=float), np.asarray(Rb, dtype=float)
    rel = np.einsum("...ij,...kj->...ik", A, B)  # Ra Rb^T
    skew = np.stack(
        [rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0], rel[..., 1, 0] - rel[..., 0, 1]],
        axis=-1,
    )
    c = (np.trace(rel, axis1=-2, axis2=-1) - 1) / 2
    return np.arctan2(np.linalg.norm(skew, axis=-1) / 2, c)


def orientation_error(R_des: Any, R: Any) -> Any:
    """(1/2) vee(R_d R^T - R R_d^T) = sin(theta) u for the rotation theta u from R to R_d (base
    axes): equal to log(R_d R^T) to second order, smooth everywhere (so CasADi can differentiate
    it at zero error, where log's arccos cannot), and zero only where the frames agree or are half
    a turn apart. Works on numpy arrays and on CasADi expressions."""
    if isinstance(R_des, np.ndarray) and isinstance(R, np.ndarray):
        E = R_des @ R.T
        return 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    E = ca.mtimes(R_des, R.T)
    return 0.5 * ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
