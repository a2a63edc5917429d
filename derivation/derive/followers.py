"""The cooperative reduction's CasADi side: arms whose joints follow by inverse kinematics, and the
per-arm maps the runtime needs (``arm_configurations``, ``constraint_map``, ``squeeze_torques``).

A follower arm i keeps its tool point on a contact point c_i(q) that the first arm's joints move.
phi_i(q) solves p_i(q_i) = c_i(q) by a fixed number of Newton steps from the first-order predictor
q_i,nom + W_i,nom (q - q_nom) (pure SX: serialisable and C-generatable, no solver object). From the
implicit function theorem, with J_i = dp_i/dq_i and J_c = dc_i/dq,

    W_i = J_i^-1 J_c,    W_i' = J_i^-1 (J_c' - J_i'(q_i') W_i),    q_i' = W_i q',

and the arm enters the reduced model through its own derived H_i, C_i, G_i and Y_i:
X += W^T H_i W, C_r += W^T C_i W + W^T H_i W', G_r += W^T G_i and
Y_r += W^T Y_i(phi, W q', W v, W a + W' v) B_i, where B_i writes the arm's raw parameters in the
cooperative ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import sympy as sp

from coopgen.contract import KINEMATICS

from ..emit.casadi.printer import contract_function, spd_solve, to_casadi

if TYPE_CHECKING:
    from ..describe.cooperative import CooperativeDescription
    from .system import DerivedSystem

NEWTON_STEPS = 8  # from the predictor the error falls quadratically: 8 steps reach machine precision


@dataclass
class Follower:
    """An arm i >= 2 whose joints follow the first arm's through its point contact."""

    index: int
    system: DerivedSystem
    contact: sp.Matrix  # the contact point in arm i's base frame, as a function of q
    q_nominal: np.ndarray
    identity: bool  # phi_i(q) = q exactly
    raw_map: sp.Matrix | None = None  # arm i's raw parameters = raw_map * pi


def _mat(x: ca.SX, rows: int, cols: int) -> ca.SX:
    return ca.reshape(x, rows, cols)


def _follower(
    f: Follower, c: ca.SX, Jc: ca.SX, Q: ca.SX, QD: ca.SX, q1_nom: np.ndarray, PI: ca.SX, V: ca.SX, A: ca.SX
) -> dict[str, ca.SX]:
    sys_ = f.system
    nf, n = sys_.n, Q.numel()
    qb, qdb, vb, ab = (ca.SX.sym(s, nf) for s in ("qb", "qdb", "vb", "ab"))
    pib = ca.SX.sym("pib", len(sys_.pi))
    smap: dict[sp.Symbol, ca.SX] = {}
    for syms, sx in ((sys_.q, qb), (sys_.qd, qdb), (sys_.v, vb), (sys_.a, ab), (sys_.pi, pib)):
        for k, s in enumerate(syms):
            smap[s] = sx[k]
    pB, JB, HB, CB, GB, YB = to_casadi(
        [sys_.tool_position, sys_.tool_jacobian, sys_.H, sys_.C, sys_.G, sys_.Y], smap
    )
    u = ca.SX.sym("u", nf)
    fk = ca.Function("fk", [qb], [pB, JB])
    jbdot = ca.Function("jbdot", [qb, u], [_mat(ca.jacobian(ca.vec(JB), qb) @ u, 3, nf)])
    dyn = ca.Function("dyn", [qb, qdb, vb, ab, pib], [HB, CB, GB, YB])

    # Predictor from the nominal pose, then Newton on p_i(x) = c(q).
    c_nom_f = ca.Function("c", [Q], [c, Jc])
    _, Jc_nom = c_nom_f(ca.DM(q1_nom))
    _, JB_nom = fk(ca.DM(f.q_nominal))
    W_nom = np.linalg.solve(np.array(JB_nom), np.array(Jc_nom))
    x = ca.DM(f.q_nominal) + ca.DM(W_nom) @ (Q - ca.DM(q1_nom))
    for _ in range(NEWTON_STEPS):
        p, J = fk(x)
        x = x - ca.solve(J, p - c)
    phi = x
    p, J = fk(phi)
    W = ca.solve(J, Jc)
    Jc_dot = _mat(ca.jacobian(ca.vec(Jc), Q) @ QD, 3, n)
    qd_i = W @ QD
    Wd = ca.solve(J, Jc_dot - jbdot(phi, qd_i) @ W)
    B = ca.DM(np.array(f.raw_map.evalf(), dtype=float)) if f.raw_map is not None else None
    H_i, C_i, G_i, Y_i = dyn(phi, qd_i, W @ V, W @ A + Wd @ V, B @ PI)
    return {
        "phi": phi,
        "residual": p - c,
        "W": W,
        "J": J,
        "X": W.T @ H_i @ W,
        "C": W.T @ C_i @ W + W.T @ H_i @ Wd,
        "G": W.T @ G_i,
        "Y": W.T @ Y_i @ B,
    }


def build_functions(
    desc: CooperativeDescription,
    systems: list[DerivedSystem],
    followers: list[Follower],
    grasp_points: list[sp.Matrix],
    q: list[sp.Symbol],
    qd: list[sp.Symbol],
    v: list[sp.Symbol],
    a: list[sp.Symbol],
    pi: list[sp.Symbol],
    symbolic: dict[str, sp.Matrix] | None,
    q1_nominal: np.ndarray,
) -> dict[str, ca.Function]:
    """The per-arm maps always; with ``symbolic`` (the first arm's and the object's part) also the
    full reduced model under the single-arm Function names."""
    n, K = len(q), len(pi)
    Q, QD, V, A = (ca.SX.sym(s, n) for s in ("q", "qd", "v", "a"))
    PI = ca.SX.sym("pi", K)
    symbols: dict[sp.Symbol, ca.SX] = {}
    for syms, sx in ((q, Q), (qd, QD), (v, V), (a, A), (pi, PI)):
        for k, s in enumerate(syms):
            symbols[s] = sx[k]
    arm1 = systems[0]
    frame = [arm1.tool_rotation, arm1.tool_frame_jacobian, arm1.tool_frame_jdot_qd]
    mats = [arm1.tool_position, arm1.tool_jacobian, arm1.tool_jdot_qd, *frame] + list(grasp_points)
    for f in followers:
        if f.identity:
            mats.append(f.system.tool_jacobian.subs(dict(zip(f.system.q, q))))
        else:
            mats += [f.contact, f.contact.jacobian(sp.Matrix(q))]
    names = ["H", "C", "G", "Y"]
    if symbolic is not None:
        mats += [symbolic[k] for k in names]
    sx = to_casadi(mats, symbols)
    tool, J1, jdq, R1, F1, fdq = sx[:6]
    points = sx[6 : 6 + len(grasp_points)]
    k = 6 + len(grasp_points)

    configs, maps, jacobians, residuals, parts = [Q], [ca.SX.eye(n)], [J1], [], []
    for f in followers:
        if f.identity:
            configs.append(Q)
            maps.append(ca.SX.eye(n))
            jacobians.append(sx[k])
            k += 1
        else:
            part = _follower(f, sx[k], sx[k + 1], Q, QD, q1_nominal, PI, V, A)
            k += 2
            configs.append(part["phi"])
            maps.append(part["W"])
            jacobians.append(part["J"])
            residuals.append(part["residual"])
            parts.append(part)

    values: dict[str, ca.SX] = {"q": Q, "q_arms": ca.vertcat(*configs), "W": ca.vertcat(*maps)}
    out = {name: contract_function(name, values) for name in ("arm_configurations", "constraint_map")}
    if residuals:
        values["residual"] = ca.vertcat(*residuals)
        out["constraint_residual"] = contract_function("constraint_residual", values)
    if len(desc.arms) == 2:
        # Internal force along the contact line: +u on the object from the first arm, -u from the
        # second. A rigid body's two points move equally along the line joining them, so these
        # torques do no work on the reduced coordinates.
        d = points[1] - points[0]
        u = d / ca.norm_2(d)
        torques = []
        for i, (arm, J) in enumerate(zip(desc.arms, jacobians)):
            R_1i = np.array((desc.arms[0].R.T * arm.R).evalf(), dtype=float)
            sign = 1.0 if i == 0 else -1.0
            torques.append(J.T @ (ca.DM(R_1i.T) @ (sign * u)))
        values["tau_arms"] = ca.vertcat(*torques)
        out["squeeze_torques"] = contract_function("squeeze_torques", values)
    if symbolic is None:
        return out

    X, C, G, Y = sx[k], sx[k + 1], sx[k + 2], sx[k + 3]
    for part in parts:
        X, C, G, Y = X + part["X"], C + part["C"], G + part["G"], Y + part["Y"]
    qdd, tau = ca.SX.sym("qdd", n), ca.SX.sym("tau", n)
    values.update(qd=QD, v=V, a=A, pi=PI, qdd=qdd, tau=tau, H=X, C=C, G=G, Y=Y, p=tool, Jp=J1, jpdot_qd=jdq)
    values.update(R=R1, J=F1, jdot_qd=fdq)
    for name in ("H", "C", "G", "Y", *KINEMATICS):
        out[name] = contract_function(name, values)
    out["inverse_dynamics"] = contract_function("inverse_dynamics", {**values, "tau": X @ qdd + C @ QD + G})
    out["forward_dynamics"] = contract_function(
        "forward_dynamics", {**values, "qdd": spd_solve(X, tau - C @ QD - G)}
    )
    return out
