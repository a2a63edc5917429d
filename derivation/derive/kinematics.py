"""Forward kinematics and Jacobians of a serial chain of revolute and prismatic joints, symbolically.

Link i is moved by joint i. Its frame is its parent's frame translated by ``joint.origin`` and turned
by the fixed ``joint.rpy`` (URDF order: R = Rz(yaw) Ry(pitch) Rx(roll)); a revolute joint then turns
it by q_i about ``joint.axis``, a prismatic one translates it by q_i along that axis (both as URDF
defines them). Lengths stay symbolic where the description names them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..describe.arm import ArmDescription
from ..describe.rotations import exact, rot_axis, rot_rpy


@dataclass
class ChainKinematics:
    q: list[sp.Symbol]
    rotations: list[sp.Matrix]  # world <- link i
    origins: list[sp.Matrix]  # link i's frame origin in the world (base) frame
    axes: list[sp.Matrix]  # joint i's axis in the world frame
    tool_position: sp.Matrix
    tool_jacobian: sp.Matrix
    # Per joint, in its parent's frame: the offset to link i's origin (for a prismatic joint it
    # includes the slide q_i) and the turn rpy * rot(axis, q_i); and the joint axis in link i's own
    # frame (neither a turn about an axis nor a slide along it moves the axis).
    offsets: list[sp.Matrix] = field(default_factory=list)
    local_rotations: list[sp.Matrix] = field(default_factory=list)
    local_axes: list[sp.Matrix] = field(default_factory=list)
    prismatic: list[bool] = field(default_factory=list)
    # The tool frame: world <- tool (the tool link's rotation turned by the tool rpy), and its
    # geometric Jacobian in the world frame, [v of the tool origin; w] as a 6 x n matrix of q'.
    tool_rotation: sp.Matrix | None = None
    tool_geometric_jacobian: sp.Matrix | None = None

    def is_prismatic(self, j: int) -> bool:
        return bool(self.prismatic) and self.prismatic[j]

    def body_jacobian(self, i: int) -> sp.Matrix:
        """[v; w] of link i's frame origin, in link i's frame, as a 6 x n matrix of q'.

        Built from the local transforms between joint j and link i only, never through the world
        frame: R_i^T R_j would leave sin^2 + cos^2 of the joints before j unreduced and make H
        several times larger than it is."""
        n = len(self.q)
        cols = [sp.zeros(6, 1) for _ in range(n)]
        rot = sp.eye(3)  # link i <- link j
        arm = sp.zeros(3, 1)  # from joint j's origin to link i's origin, in link i's frame
        for j in range(i, -1, -1):
            w = rot * self.local_axes[j]
            if self.is_prismatic(j):
                cols[j] = sp.Matrix.vstack(w, sp.zeros(3, 1))
            else:
                cols[j] = sp.Matrix.vstack(w.cross(arm), w)
            if j > 0:
                rot = rot * self.local_rotations[j].T
                arm = arm + rot * self.offsets[j]
        return sp.Matrix.hstack(*cols)

    def origin_jacobian(self, i: int) -> sp.Matrix:
        return self.origins[i].jacobian(sp.Matrix(self.q))

    def angular_jacobian(self, i: int) -> sp.Matrix:
        n = len(self.q)
        cols = [self.axes[j] if j <= i and not self.is_prismatic(j) else sp.zeros(3, 1) for j in range(n)]
        return sp.Matrix.hstack(*cols)


def joint_symbols(n: int) -> list[sp.Symbol]:
    return list(sp.symbols(f"q1:{n + 1}", real=True))


def chain_kinematics(desc: ArmDescription, q: list[sp.Symbol] | None = None) -> ChainKinematics:
    q = q if q is not None else joint_symbols(desc.n)
    rot = sp.eye(3)
    pos = sp.zeros(3, 1)
    rotations, origins, axes = [], [], []
    offsets, local_rotations, local_axes, prismatic = [], [], [], []
    for i, link in enumerate(desc.links):
        offset = sp.Matrix(link.joint_origin)
        fixed = rot_rpy(link.joint_rpy)
        axis = sp.Matrix([exact(a) for a in link.joint_axis])
        slides = link.joint_type == "prismatic"
        if slides:
            local = fixed
            offset = offset + fixed * axis * q[i]
        else:
            local = fixed * rot_axis(link.joint_axis, q[i])
        pos = pos + rot * offset
        axes.append(rot * fixed * axis)
        rot = rot * local
        rotations.append(rot)
        origins.append(pos)
        offsets.append(offset)
        local_rotations.append(local)
        local_axes.append(axis)
        prismatic.append(slides)
    t = desc.tool_link
    tool = origins[t] + rotations[t] * sp.Matrix(desc.tool_point)
    tool_jacobian = tool.jacobian(sp.Matrix(q))
    kin = ChainKinematics(
        q=q,
        rotations=rotations,
        origins=origins,
        axes=axes,
        tool_position=tool,
        tool_jacobian=tool_jacobian,
        offsets=offsets,
        local_rotations=local_rotations,
        local_axes=local_axes,
        prismatic=prismatic,
        tool_rotation=rotations[t] * rot_rpy(desc.tool_rpy),
    )
    kin.tool_geometric_jacobian = sp.Matrix.vstack(tool_jacobian, kin.angular_jacobian(t))
    return kin
