"""The object-space reduction of a cell: two arms holding one object, in the object's pose.

Coordinates x = (p_o, quaternion, s) (``object_ik.py``), velocity V = (xi, s') with the object's
twist xi = [v; w] (world axes, v of the object frame's origin; ``object_body.py``) and the posture
joints' rates s'. Arm i's joint rates follow from V: its tool frame moves with the object,
J_w q_i' = A_i xi with A_i = [[I, -[r_i]x], [0, I]] (r_i = R_o a_i; the top rows only for a point
contact), and its posture joints move at their rates. With the square K_i = [J_w rows; E_i] (E_i
picks the posture joints) and B_i = [A_i 0; 0 S_i] (S_i picks arm i's entries of s'):

    q_i' = W_i V,   W_i = K_i^-1 B_i,   W_i' = K_i^-1 (B_i' - K_i' W_i).

The part K_i^-1 [0; s'] lies in the null space of J_w: a redundant arm's joint rates split into
the part that moves the grasp and a null-space part whose coordinate is a joint angle (an
integrable choice: the pseudo-inverse's null-space velocity is not the rate of any coordinate, and
the Christoffel structure below needs coordinates). D'Alembert's principle on the closed chain
(arm i feels -f_i from the object; H_i q_i'' + C_i q_i' + G_i = tau_i - J_w^T f_i) gives

    Lambda(x) V' + mu(x, V) V + g(x) = F = sum_i W_i^T tau_i,
    Lambda = M_o + sum_i W_i^T H_i W_i,    (= M_o + sum J_i^-T H_i J_i^-1 through the grasp maps)
    mu = mu_o + sum_i W_i^T (H_i W_i' + C_i W_i),    g = g_o + sum_i W_i^T G_i,

with the object's terms in the twist rows. Lambda' - 2 mu is skew (each W^T (H' - 2C) W is, so is
W'^T H W - W^T H W', and so is the object's part). Everything is linear in the stacked parameters
(arm 1's ten per body, arm 2's, then the object's ten), and the regressor is

    Y_o(x, V, v, a) = [Y_obj(R_o, xi, v, a) ...] + sum_i W_i^T Y_i(q_i, W_i V, W_i v, W_i a + W_i' v).

The wrench split: for a generalized force F the motion is V' = Lambda^-1 (F - mu V - g); the object
then needs w_o = M_o V'_xi + mu_o xi + g_o, shared among the grasps by the minimum-norm
f = G^+ w_o (G = [A_1^T A_2^T]) plus an internal wrench that does not move it; each arm's torque
is what carries it along that motion and applies f_i: tau_i = H_i q_i'' + C_i q_i' + G_i + J_w^T f_i,
for which sum_i W_i^T tau_i = F exactly. The internal wrench y (object axes) is the wrench arm 1
applies about the object's origin against arm 2: f_int = (I - G^+ G) [G_1^+ X y; -G_2^+ X y],
X = diag(R_o, R_o); for two rigid grasps it is moved by nothing (G f_int = 0 already).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..emit.casadi.printer import spd_solve
from .object_body import object_regressor, object_terms, skew
from .object_ik import HeldArm, split_pose


@dataclass
class Cell:
    """The held arms, the nominal configuration and gravity (m/s^2 along -z)."""

    arms: list[HeldArm]
    x_nominal: np.ndarray
    gravity: float

    @property
    def k(self) -> int:
        """Posture coordinates."""
        return sum(len(a.posture) for a in self.arms)

    @property
    def n(self) -> int:
        return 6 + self.k

    @property
    def nx(self) -> int:
        return 7 + self.k

    @property
    def m(self) -> int:
        return sum(a.blocks.n for a in self.arms)

    @property
    def n_wrench(self) -> int:
        return sum(a.rows for a in self.arms)

    @property
    def n_params(self) -> int:
        return sum(a.blocks.n_params for a in self.arms) + 10

    def param_blocks(self) -> list[slice]:
        """Where each arm's parameters, then the object's, sit in the stacked vector."""
        out, k = [], 0
        for a in self.arms:
            out.append(slice(k, k + a.blocks.n_params))
            k += a.blocks.n_params
        return out + [slice(k, k + 10)]


@dataclass
class ArmMotion:
    """Arm i at a state: joints, W_i, joint rates, W_i', its Jacobian's constraint rows and A_i."""

    q: ca.SX
    W: ca.SX
    qd: ca.SX
    Wd: ca.SX
    J: ca.SX
    A: ca.SX


def grasp_rows(arm: HeldArm, r: ca.SX) -> ca.SX:
    """A_i: the tool frame's twist rows (6, or the 3 of the point's velocity) from the object's."""
    top = ca.horzcat(ca.SX.eye(3), -skew(r))
    if arm.kind == "point":
        return top
    return ca.vertcat(top, ca.horzcat(ca.SX.zeros(3, 3), ca.SX.eye(3)))


def arm_motion(cell: Cell, i: int, x: ca.SX, q: ca.SX, V: ca.SX) -> ArmMotion:
    arm = cell.arms[i]
    n_i, rows, n = arm.blocks.n, arm.rows, cell.n
    offset = sum(len(a.posture) for a in cell.arms[:i])
    _, R_o, _ = split_pose(x)
    _, _, J = arm.blocks.fk(q)
    r = R_o @ ca.DM(arm.at)
    A = grasp_rows(arm, r)
    E = ca.DM.zeros(len(arm.posture), n_i)
    S = ca.DM.zeros(len(arm.posture), n)
    for row, j in enumerate(arm.posture):
        E[row, j] = 1.0
        S[row, 6 + offset + row] = 1.0
    K = ca.vertcat(J[:rows, :], E)
    B = ca.vertcat(ca.horzcat(A, ca.SX.zeros(rows, cell.k)), S)
    K_inv = ca.solve(K, ca.SX.eye(n_i))
    W = K_inv @ B
    qd = W @ V
    w = V[3:6]
    top = ca.horzcat(ca.SX.zeros(3, 3), -skew(ca.cross(w, r)))  # A_i': r_i' = w x r_i
    dA = top if arm.kind == "point" else ca.vertcat(top, ca.SX.zeros(3, 6))
    dB = ca.vertcat(ca.horzcat(dA, ca.SX.zeros(rows, cell.k)), ca.SX.zeros(len(arm.posture), n))
    dK = ca.vertcat(arm.blocks.jdot(q, qd)[:rows, :], ca.SX.zeros(len(arm.posture), n_i))
    Wd = K_inv @ (dB - dK @ W)
    return ArmMotion(q, W, qd, Wd, J[:rows, :], A)


def motions(cell: Cell, x: ca.SX, qs: list[ca.SX], V: ca.SX) -> list[ArmMotion]:
    return [arm_motion(cell, i, x, q, V) for i, q in enumerate(qs)]


def pad(M: ca.SX, rows: int, cols: int) -> ca.SX:
    """M in the top-left corner of a rows x cols zero matrix."""
    out = ca.SX.zeros(rows, cols)
    out[: M.shape[0], : M.shape[1]] = M
    return out


def dynamics(cell: Cell, x: ca.SX, arms: list[ArmMotion], V: ca.SX, pi: ca.SX) -> dict[str, ca.SX]:
    """Lambda, mu, g of the module docstring (and the object's own terms)."""
    n = cell.n
    blocks = cell.param_blocks()
    _, R_o, _ = split_pose(x)
    Mo, mu_o, g_o = object_terms(R_o, V[:6], pi[blocks[-1]], cell.gravity)
    Lam, mu, g = pad(Mo, n, n), pad(mu_o, n, n), pad(g_o, n, 1)
    for arm, m, block in zip(cell.arms, arms, blocks):
        H, C, G = arm.blocks.dyn(m.q, m.qd, pi[block])
        Lam = Lam + m.W.T @ H @ m.W
        mu = mu + m.W.T @ (H @ m.Wd + C @ m.W)
        g = g + m.W.T @ G
    return {"Lambda": Lam, "mu": mu, "g": g, "M_o": Mo, "mu_o": mu_o, "g_o": g_o}


def regressor(cell: Cell, x: ca.SX, arms: list[ArmMotion], V: ca.SX, v: ca.SX, a: ca.SX) -> ca.SX:
    n = cell.n
    blocks = cell.param_blocks()
    _, R_o, _ = split_pose(x)
    Y = ca.SX.zeros(n, cell.n_params)
    Y[:6, blocks[-1]] = object_regressor(R_o, V[:6], v[:6], a[:6], cell.gravity)
    for arm, m, block in zip(cell.arms, arms, blocks):
        Y_i = arm.blocks.regressor(m.q, m.qd, m.W @ v, m.W @ a + m.Wd @ v)
        Y[:, block] = m.W.T @ Y_i
    return Y


def grasp_matrix(arms: list[ArmMotion]) -> ca.SX:
    """G = [A_1^T A_2^T]: the grasp wrenches' resultant about the object's origin, world axes."""
    return ca.horzcat(*[m.A.T for m in arms])


def internal_part(arms: list[ArmMotion], R_o: ca.SX, y: ca.SX) -> ca.SX:
    """f_int of the module docstring for the internal wrench y (object axes)."""
    G = grasp_matrix(arms)
    Gp = G.T @ ca.solve(G @ G.T, ca.SX.eye(6))
    yw = ca.diagcat(R_o, R_o) @ y
    parts = []
    for k, m in enumerate(arms):
        Gk = m.A.T
        share = Gk.T @ ca.solve(Gk @ Gk.T, yw) if Gk.shape[1] == 6 else ca.solve(Gk.T @ Gk, Gk.T @ yw)
        parts.append(share if k == 0 else -share)
    f = ca.vertcat(*parts)
    return f - Gp @ (G @ f)


def measured_internal(arms: list[ArmMotion], R_o: ca.SX, f: ca.SX) -> ca.SX:
    """The internal wrench y (object axes) of any grasp wrenches f: arm 1's share of the part of f
    that does not move the object, as a wrench about the origin."""
    G = grasp_matrix(arms)
    Gp = G.T @ ca.solve(G @ G.T, ca.SX.eye(6))
    rest = f - Gp @ (G @ f)
    rows = arms[0].A.shape[0]
    yw = arms[0].A.T @ rest[:rows]
    return ca.diagcat(R_o, R_o).T @ yw


def distribute(
    cell: Cell, x: ca.SX, arms: list[ArmMotion], V: ca.SX, F: ca.SX, y: ca.SX, pi: ca.SX, dyn: dict
) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(every arm's joint torques, every grasp wrench, the motion V') for the generalized force F
    and the internal wrench y."""
    acc = spd_solve(dyn["Lambda"], F - dyn["mu"] @ V - dyn["g"])
    w_o = dyn["M_o"] @ acc[:6] + dyn["mu_o"] @ V[:6] + dyn["g_o"]
    G = grasp_matrix(arms)
    _, R_o, _ = split_pose(x)
    f = G.T @ ca.solve(G @ G.T, w_o) + internal_part(arms, R_o, y)
    torques, k = [], 0
    for arm, m, block in zip(cell.arms, arms, cell.param_blocks()):
        qdd = m.W @ acc + m.Wd @ V
        H, C, G_i = arm.blocks.dyn(m.q, m.qd, pi[block])
        f_i = f[k : k + arm.rows]
        k += arm.rows
        torques.append(H @ qdd + C @ m.qd + G_i + m.J.T @ f_i)
    return ca.vertcat(*torques), f, acc


def pose_rate(cell: Cell, x: ca.SX, V: ca.SX) -> ca.SX:
    """x' from V: p' = v, quaternion' = 1/2 (0, w) (x) quaternion (w in world axes), s' = s'."""
    quat, w = x[3:7], V[3:6]
    qv, qw = quat[:3], quat[3]
    dv = 0.5 * (qw * w + ca.cross(w, qv))
    dw = -0.5 * ca.dot(w, qv)
    return ca.vertcat(V[:3], dv, dw, V[6:])
