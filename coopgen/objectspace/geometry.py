"""Rotations for object-space control, written once over an array namespace (``coopgen.control``'s
``ops``: numpy or CasADi), plus numpy helpers for references.

Quaternions are (x, y, z, w) (Pinocchio's order), world <- object; angular velocities are in world
axes. The orientation error is the world-frame one of Lee, Leok and McClamroch (2010) written for
R_e = R_d R^T:

    e_R = 1/2 vee(R_e - R_e^T),   R_e' = [w_d]x R_e - R_e [w]x,   e_R' = 1/2 vee(R_e' - R_e'^T),
    Psi = tr(I - R_e) >= 0,       Psi' = 2 e_R . (w_d - w),

so Psi plays for the orientation the role e^T e plays for a position (Psi = 2 (1 - cos angle) and
|e_R| = sin angle). It needs no branch and no square root, so it is one smooth expression for the
CasADi graph and the C.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def quaternion_matrix(ops: Any, q: Any) -> Any:
    """R of the quaternion (x, y, z, w), scaled to unit length (any non-zero quaternion)."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    k = 2 / (x * x + y * y + z * z + w * w)
    return ops.matrix(
        [
            [1 - k * (y * y + z * z), k * (x * y - z * w), k * (x * z + y * w)],
            [k * (x * y + z * w), 1 - k * (x * x + z * z), k * (y * z - x * w)],
            [k * (x * z - y * w), k * (y * z + x * w), 1 - k * (x * x + y * y)],
        ]
    )


def vee_skew(ops: Any, M: Any) -> Any:
    """1/2 vee(M - M^T)."""
    return ops.vector([0.5 * (M[2, 1] - M[1, 2]), 0.5 * (M[0, 2] - M[2, 0]), 0.5 * (M[1, 0] - M[0, 1])])


def skew(ops: Any, w: Any) -> Any:
    return ops.matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def orientation_error(ops: Any, R_d: Any, R: Any) -> Any:
    """e_R = 1/2 vee(R_d R^T - R R_d^T), world axes."""
    return vee_skew(ops, ops.matmul(R_d, ops.transpose(R)))


def orientation_error_rate(ops: Any, R_d: Any, R: Any, w_d: Any, w: Any) -> Any:
    """e_R' for the angular velocities w_d (of R_d) and w (of R), world axes."""
    E = ops.matmul(R_d, ops.transpose(R))
    Ed = ops.matmul(skew(ops, w_d), E) - ops.matmul(E, skew(ops, w))
    return vee_skew(ops, Ed)


def orientation_energy(ops: Any, R_d: Any, R: Any) -> Any:
    """Psi = tr(I - R_d R^T) = 2 (1 - cos of the angle between them)."""
    E = ops.matmul(R_d, ops.transpose(R))
    return 3 - (E[0, 0] + E[1, 1] + E[2, 2])


# --- numpy only -------------------------------------------------------------------------------
def quaternion_of(R: Array) -> Array:
    """The unit quaternion (x, y, z, w), w >= 0, of a rotation matrix (Shepperd's method)."""
    t = float(np.trace(R))
    k = int(np.argmax([t, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        w = 0.5 * np.sqrt(1 + t)
        q = np.array(
            [(R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w), w]
        )
    else:
        i, j, m = k - 1, k % 3, (k + 1) % 3
        v = np.zeros(3)
        v[i] = 0.5 * np.sqrt(1 + R[i, i] - R[j, j] - R[m, m])
        v[j] = (R[j, i] + R[i, j]) / (4 * v[i])
        v[m] = (R[m, i] + R[i, m]) / (4 * v[i])
        q = np.array([*v, (R[m, j] - R[j, m]) / (4 * v[i])])
    return q if q[3] >= 0 else -q


def axis_angle(axis: Array, angle: float) -> Array:
    """Rodrigues: the rotation by ``angle`` about the unit ``axis``."""
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def rotation_angle(R_a: Array, R_b: Array) -> float:
    """The angle (rad) of R_a R_b^T."""
    c = (np.trace(R_a @ R_b.T) - 1) / 2
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
