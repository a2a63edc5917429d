"""The tool frame in the base frame: its position and rotation, the 6 x n geometric Jacobian
(linear velocity of the tool origin on top, angular velocity below; Pinocchio's
LOCAL_WORLD_ALIGNED) and J'(q, q') q', the tool origin's classical acceleration and the angular
acceleration when q'' = 0.

Written forward over the chain in base coordinates: each joint's origin and axis, the angular
velocity, and the accelerations at q'' = 0 (the axis of joint i turns with its parent:
z_i' = w_parent x z_i).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from .spatial import Joint, Mat, Vec, add, cross, fixed_rotation, matmul, matvec, scale
from .tape import Tape


@dataclass
class ToolFrame:
    position: Vec
    rotation: Mat
    jacobian: list[list[sp.Expr]]  # 6 x n
    jdot_qd: Vec  # 6


def tool_frame(
    t: Tape,
    joints: Sequence[Joint],
    tool_link: int,
    tool_point: Vec,
    tool_rpy: tuple[float, float, float],
    qd: Sequence[sp.Expr],
) -> ToolFrame:
    zero = [sp.Integer(0)] * 3
    R: Mat = [[sp.Integer(int(i == j)) for j in range(3)] for i in range(3)]
    origin, w, dw, acc = zero, zero, zero, zero  # acc: the origin's acceleration at q'' = 0
    origins, axes = [], []
    for J, r in zip(joints[: tool_link + 1], qd):
        d = matvec(t, R, J.p)
        origin = add(t, origin, d)
        acc = add(t, acc, cross(t, dw, d), cross(t, w, cross(t, w, d)))
        R = matmul(t, R, J.R)
        z = matvec(t, R, J.axis)
        if J.kind == "revolute":
            dw = add(t, dw, scale(t, r, cross(t, w, z)))
            w = add(t, w, scale(t, r, z))
        else:
            acc = add(t, acc, scale(t, 2 * r, cross(t, w, z)))
        origins.append(origin)
        axes.append(z)
    d = matvec(t, R, tool_point)
    position = add(t, origin, d)
    acc = add(t, acc, cross(t, dw, d), cross(t, w, cross(t, w, d)))
    n = len(joints)
    cols = []
    for j in range(n):
        if j > tool_link:
            cols.append([sp.Integer(0)] * 6)
        elif joints[j].kind == "revolute":
            arm = add(t, position, scale(t, -1, origins[j]))
            cols.append(cross(t, axes[j], arm) + axes[j])
        else:
            cols.append(axes[j] + zero)
    jac = [[cols[j][r] for j in range(n)] for r in range(6)]
    rotation = matmul(t, R, fixed_rotation(tool_rpy))
    return ToolFrame(position, rotation, jac, acc + dw)
