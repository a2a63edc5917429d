"""Forward kinematics and Jacobians of a serial revolute chain, symbolically.

Link i is moved by joint i. Its frame is its parent's frame translated by ``joint.origin``,
turned by the fixed ``joint.rpy`` (URDF order: R = Rz(yaw) Ry(pitch) Rx(roll)) and then by q_i about
``joint.axis``. Lengths stay symbolic where the description names them.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .description import ArmDescription


def exact(x: float) -> sp.Expr:
    """A float as the exact decimal it was written as (0.4 -> 2/5), so identities stay exact."""
    return sp.Rational(repr(float(x)))


def rot_axis(axis: tuple[float, float, float], angle: sp.Expr) -> sp.Matrix:
    """Rodrigues' rotation about a unit axis."""
    k = sp.Matrix([exact(a) for a in axis])
    kx = skew(k)
    return sp.eye(3) + sp.sin(angle) * kx + (1 - sp.cos(angle)) * kx * kx


def rot_rpy(rpy: tuple[float, float, float]) -> sp.Matrix:
    r, p, y = (exact(v) for v in rpy)
    rx = rot_axis((1.0, 0.0, 0.0), r)
    ry = rot_axis((0.0, 1.0, 0.0), p)
    rz = rot_axis((0.0, 0.0, 1.0), y)
    return rz * ry * rx


def skew(v: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


@dataclass
class ChainKinematics:
    q: list[sp.Symbol]
    rotations: list[sp.Matrix]  # world <- link i
    origins: list[sp.Matrix]  # link i's frame origin in the world (base) frame
    axes: list[sp.Matrix]  # joint i's axis in the world frame
    tool_position: sp.Matrix
    tool_jacobian: sp.Matrix

    def origin_jacobian(self, i: int) -> sp.Matrix:
        return self.origins[i].jacobian(sp.Matrix(self.q))

    def angular_jacobian(self, i: int) -> sp.Matrix:
        n = len(self.q)
        cols = [self.axes[j] if j <= i else sp.zeros(3, 1) for j in range(n)]
        return sp.Matrix.hstack(*cols)


def joint_symbols(n: int) -> list[sp.Symbol]:
    return list(sp.symbols(f"q1:{n + 1}", real=True))


def chain_kinematics(desc: ArmDescription, q: list[sp.Symbol] | None = None) -> ChainKinematics:
    q = q if q is not None else joint_symbols(desc.n)
    rot = sp.eye(3)
    pos = sp.zeros(3, 1)
    rotations, origins, axes = [], [], []
    for i, link in enumerate(desc.links):
        pos = pos + rot * sp.Matrix(link.joint_origin)
        rot = rot * rot_rpy(link.joint_rpy)
        axes.append(rot * sp.Matrix([exact(a) for a in link.joint_axis]))
        rot = rot * rot_axis(link.joint_axis, q[i])
        rotations.append(rot)
        origins.append(pos)
    t = desc.tool_link
    tool = origins[t] + rotations[t] * sp.Matrix(desc.tool_point)
    return ChainKinematics(
        q=q,
        rotations=rotations,
        origins=origins,
        axes=axes,
        tool_position=tool,
        tool_jacobian=tool.jacobian(sp.Matrix(q)),
    )
