"""Lagrangian dynamics of a serial chain of revolute and prismatic joints: H from the kinetic
energy, C from Christoffel symbols, G from the potential. The joint kinds differ only in the body
Jacobians and frames (kinematics.py); everything here holds for both.

Each link enters through its ten standard inertial parameters about its own frame origin,
(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) in Pinocchio's order, so H and the
potential are linear in them by construction. The kinetic energy of link i is
1/2 [v; w]^T M_i [v; w] with v, w the origin's velocity and the angular velocity in the link frame
and M_i = [[m 1, S(mc)^T], [S(mc), I_o]].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..describe.arm import ArmDescription
from ..describe.rotations import skew
from .kinematics import ChainKinematics

STANDARD_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def standard_symbols(n: int) -> list[list[sp.Symbol]]:
    return [[sp.Symbol(f"{p}_{i + 1}", real=True) for p in STANDARD_NAMES] for i in range(n)]


def standard_values(desc: ArmDescription) -> list[list[sp.Expr]]:
    """The ten standard parameters of each link from its mass, CoM and inertia about the CoM."""
    out = []
    for link in desc.links:
        m = link.mass
        c = sp.Matrix(link.com)
        i = link.inertia
        ic = sp.Matrix(
            [[i["xx"], i["xy"], i["xz"]], [i["xy"], i["yy"], i["yz"]], [i["xz"], i["yz"], i["zz"]]]
        )
        # Parallel axis theorem: I_o = I_c + m (c.c 1 - c c^T).
        io = ic + m * ((c.T * c)[0, 0] * sp.eye(3) - c * c.T)
        mc = m * c
        out.append([m, mc[0], mc[1], mc[2], io[0, 0], io[0, 1], io[1, 1], io[0, 2], io[1, 2], io[2, 2]])
    return out


def spatial_inertia(p: list[sp.Expr]) -> sp.Matrix:
    m, mx, my, mz, ixx, ixy, iyy, ixz, iyz, izz = p
    s = skew(sp.Matrix([mx, my, mz]))
    io = sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return sp.Matrix(sp.BlockMatrix([[m * sp.eye(3), s.T], [s, io]]))


@dataclass
class StandardDynamics:
    """H(q) and the potential energy, linear in the standard parameter symbols."""

    q: list[sp.Symbol]
    params: list[list[sp.Symbol]]
    H: sp.Matrix
    potential: sp.Expr
    # dH/dp for each standard parameter p, built directly: differentiating the summed H is slow.
    H_parts: dict[sp.Symbol, sp.Matrix] = field(default_factory=dict)

    @property
    def G(self) -> sp.Matrix:
        return sp.Matrix([self.potential]).jacobian(sp.Matrix(self.q)).T


def standard_dynamics(kin: ChainKinematics, gravity: float | sp.Expr) -> StandardDynamics:
    n = len(kin.q)
    params = standard_symbols(n)
    H = sp.zeros(n, n)
    parts: dict[sp.Symbol, sp.Matrix] = {}
    potential = sp.Integer(0)
    g = sp.nsimplify(gravity, rational=True) if not isinstance(gravity, sp.Basic) else gravity
    for i in range(n):
        jb = kin.body_jacobian(i)
        for k, p in enumerate(params[i]):
            unit = [sp.Integer(1) if j == k else sp.Integer(0) for j in range(len(params[i]))]
            parts[p] = jb.T * spatial_inertia(unit) * jb
            H += p * parts[p]
        m, mc = params[i][0], sp.Matrix(params[i][1:4])
        potential += g * (m * kin.origins[i][2] + (kin.rotations[i] * mc)[2])
    return StandardDynamics(q=kin.q, params=params, H=H, potential=potential, H_parts=parts)


def christoffel_matrix(H: sp.Matrix, q: list[sp.Symbol], qd: list[sp.Symbol]) -> sp.Matrix:
    """C(q, q') with C_ij = sum_k Gamma_ijk q'_k, the choice that makes H' - 2C skew."""
    n = len(q)
    dH = [H.diff(qk) for qk in q]
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sum((dH[k][i, j] + dH[j][i, k] - dH[i][j, k]) * qd[k] for k in range(n)) / 2
    return C
