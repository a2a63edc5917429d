"""Recursions over a serial chain, written on a tape: Newton-Euler with two velocities (inverse
dynamics, the Slotine-Li regressor, the Christoffel C), the composite-rigid-body H, and H's
LDL^T factor for forward dynamics.

The two-velocity recursion. With v_i = J_i q' and u_i = J_i v the body velocities from q' and from
v, the Christoffel-consistent factorisation of Echeandia & Wensing (2021), for chains of one-DoF
joints, is C(q, q') = sum_i J_i^T (I_i J'_i + B_i(v_i) J_i) with
B(I, v) u = 1/2 [v x* (I u) - I (v x u) + u x* (I v)], all in base coordinates. In body i's own
coordinates the derivative of the Jacobian gains a term, (J'_i)_base seen in body i = J'_i + v_i x J_i,
so H a + C v + G = sum_i J_i^T f_i with, in body coordinates,

    alpha_i = X_i alpha_parent + S_i a_i + (X_i u_parent) x S_i q'_i      (J_i a + J'_i v - a_g)
    f_i     = I_i (alpha_i + 1/2 v_i x u_i) + 1/2 [v_i x* (I_i u_i) + u_i x* (I_i v_i)]

and the joint torques are the projections of the forces summed from the tip down. With v = q'
this is ordinary Newton-Euler (f_i = I_i alpha_i + v_i x* I_i v_i). The tests hold C to the
Lagrangian derivation's Christoffel C symbolically and to Pinocchio's computeCoriolisMatrix. f_i is
linear in body i's ten parameters, so column k of the regressor is f_i at the unit parameter vector
e_k, projected on joint j's motion seen in body i (S_j^(i) = X_i ... X_{j+1} S_j).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from .spatial import (
    Force,
    Joint,
    Motion,
    add,
    cross,
    cross_motion,
    inertia_times,
    inertia_to_parent,
    matvec,
    rotational,
    scale,
)
from .tape import Tape

ZERO6: Motion = [sp.Integer(0)] * 6
HALF = sp.Rational(1, 2)


def _body_motions(t: Tape, joints: Sequence[Joint], rates: Sequence[sp.Expr]) -> list[Motion]:
    out, prev = [], ZERO6
    for J, r in zip(joints, rates):
        prev = add(t, J.to_child(t, prev), J.motion(r))
        out.append(prev)
    return out


def _accelerations(
    t: Tape, joints: Sequence[Joint], qd: Sequence[sp.Expr], v: Sequence[sp.Expr], a: Sequence[sp.Expr], g
) -> list[Motion]:
    """alpha_i = J_i a + J'_i v - a_g in body i (the base accelerates up by g: gravity)."""
    out = []
    prev_alpha = [sp.Integer(0), sp.Integer(0), g] + [sp.Integer(0)] * 3
    prev_u = ZERO6
    for J, r, vi, ai in zip(joints, qd, v, a):
        u_in = J.to_child(t, prev_u)
        alpha = add(t, J.to_child(t, prev_alpha), J.motion(ai), cross_motion(t, u_in, J.motion(r)))
        prev_alpha, prev_u = alpha, add(t, u_in, J.motion(vi))
        out.append(alpha)
    return out


def body_force(t: Tape, p: Sequence[sp.Expr], alpha: Motion, vel: Motion, u: Motion, same: bool) -> Force:
    """f = I (alpha + 1/2 vel x u) + 1/2 [vel x* (I u) + u x* (I vel)] for a body with standard
    parameters p = (m, h, I_o), in the form it simplifies to (``same``: u = vel):

        g   = alpha_lin + w x u_lin                       (w, u_w: the angular parts of vel, u)
        f   = m g + (alpha_ang + w x u_w) x h + u_w x (w x h)
        n   = h x g + I_o (alpha_ang + 1/2 w x u_w) + 1/2 [w x I_o u_w + u_w x I_o w]

    (with u = vel: f = m g + alpha_ang x h + w x (w x h), n = h x g + I_o alpha_ang + w x I_o w)."""
    m, h, Io = p[0], list(p[1:4]), rotational(list(p))
    al, aw, w, ul, uw = alpha[:3], alpha[3:], vel[3:], u[:3], u[3:]
    g = add(t, al, cross(t, w, ul))
    if same:
        lin = add(t, scale(t, m, g), cross(t, aw, h), cross(t, w, cross(t, w, h)))
        ang = add(t, cross(t, h, g), matvec(t, Io, aw), cross(t, w, matvec(t, Io, w)))
        return lin + ang
    wu = cross(t, w, uw)
    lin = add(t, scale(t, m, g), cross(t, add(t, aw, wu), h), cross(t, uw, cross(t, w, h)))
    spin = add(t, cross(t, w, matvec(t, Io, uw)), cross(t, uw, matvec(t, Io, w)))
    ang = add(t, cross(t, h, g), matvec(t, Io, add(t, aw, scale(t, HALF, wu))), scale(t, HALF, spin))
    return lin + ang


def newton_euler(
    t: Tape,
    joints: Sequence[Joint],
    params: Sequence[Sequence[sp.Expr]],
    qd: Sequence[sp.Expr],
    v: Sequence[sp.Expr],
    a: Sequence[sp.Expr],
    g: sp.Expr,
) -> list[sp.Expr]:
    """H(q) a + C(q, q') v + G(q) with the Christoffel C, for inertial parameters ``params`` (ten per
    body, tape values). Pass v = q' for inverse dynamics, zeros for what should vanish."""
    same = list(v) == list(qd)
    vel = _body_motions(t, joints, qd)
    u = vel if same else _body_motions(t, joints, v)
    alpha = _accelerations(t, joints, qd, v, a, g)
    n = len(joints)
    tau: list[sp.Expr] = [sp.Integer(0)] * n
    carried: Force = ZERO6
    for i in range(n - 1, -1, -1):
        f = add(t, body_force(t, params[i], alpha[i], vel[i], u[i], same), carried)
        tau[i] = joints[i].project(t, f)
        carried = joints[i].to_parent(t, f) if i > 0 else ZERO6
    return tau


def jacobian_columns(t: Tape, joints: Sequence[Joint]) -> list[list[Motion]]:
    """cols[i][j] = S_j^(i), joint j's unit motion seen in body i (j <= i)."""
    cols: list[list[Motion]] = []
    for i, J in enumerate(joints):
        row = [J.to_child(t, m) for m in cols[i - 1]] if i else []
        row.append(J.motion(sp.Integer(1)))
        cols.append(row)
    return cols


def standard_basis() -> list[list[sp.Expr]]:
    return [[sp.Integer(int(k == j)) for k in range(10)] for j in range(10)]


def regressor(
    t: Tape,
    joints: Sequence[Joint],
    qd: Sequence[sp.Expr],
    v: Sequence[sp.Expr],
    a: Sequence[sp.Expr],
    g: sp.Expr,
) -> list[list[sp.Expr]]:
    """Y(q, q', v, a) in the standard parameters: n rows, 10 columns per body."""
    same = list(v) == list(qd)
    vel = _body_motions(t, joints, qd)
    u = vel if same else _body_motions(t, joints, v)
    alpha = _accelerations(t, joints, qd, v, a, g)
    cols = jacobian_columns(t, joints)
    n = len(joints)
    Y = [[sp.Integer(0)] * (10 * n) for _ in range(n)]
    for i in range(n):
        for k, e in enumerate(standard_basis()):
            f = body_force(t, e, alpha[i], vel[i], u[i], same)
            for j in range(i + 1):
                Y[j][10 * i + k] = t.dot(cols[i][j], f)
    return Y


def mass_matrix(t: Tape, joints: Sequence[Joint], params: Sequence[Sequence[sp.Expr]]) -> list[list[sp.Expr]]:
    """H by the composite-rigid-body algorithm: composite inertias from the tip down, then each
    column's force carried down the chain."""
    n = len(joints)
    composite = [list(p) for p in params]
    for i in range(n - 1, 0, -1):
        moved = inertia_to_parent(t, joints[i], composite[i])
        composite[i - 1] = add(t, composite[i - 1], moved)
    H = [[sp.Integer(0)] * n for _ in range(n)]
    for i in range(n):
        f = inertia_times(t, composite[i], joints[i].motion(sp.Integer(1)))
        H[i][i] = joints[i].project(t, f)
        for k in range(i, 0, -1):
            f = joints[k].to_parent(t, f)
            H[k - 1][i] = H[i][k - 1] = joints[k - 1].project(t, f)
    return H


def coriolis_matrix(
    t: Tape, joints: Sequence[Joint], params: Sequence[Sequence[sp.Expr]], qd: Sequence[sp.Expr]
) -> list[list[sp.Expr]]:
    """The Christoffel C(q, q'), column j from the two-velocity recursion with v = e_j, a = 0 and no
    gravity (the velocities from q' are shared by all columns)."""
    n = len(joints)
    zero = [sp.Integer(0)] * n
    C = [[sp.Integer(0)] * n for _ in range(n)]
    for j in range(n):
        e = [sp.Integer(int(k == j)) for k in range(n)]
        col = newton_euler(t, joints, params, qd, e, zero, sp.Integer(0))
        for i in range(n):
            C[i][j] = col[i]
    return C


def ldl_solve(t: Tape, H: Sequence[Sequence[sp.Expr]], b: Sequence[sp.Expr]) -> list[sp.Expr]:
    """H^-1 b for a symmetric positive definite H through H = L D L^T (no square roots; one
    division per joint)."""
    n = len(b)
    L = [[sp.Integer(0)] * n for _ in range(n)]
    W = [[sp.Integer(0)] * n for _ in range(n)]  # W[i][k] = L[i][k] D[k]
    dinv: list[sp.Expr] = []
    for j in range(n):
        d = t.let(H[j][j] - sum((L[j][k] * W[j][k] for k in range(j)), sp.Integer(0)))
        dinv.append(t.let(1 / d))
        for i in range(j + 1, n):
            W[i][j] = t.let(H[i][j] - sum((W[i][k] * L[j][k] for k in range(j)), sp.Integer(0)))
            L[i][j] = t.let(W[i][j] * dinv[j])
    y: list[sp.Expr] = []
    for i in range(n):
        y.append(t.let(b[i] - sum((L[i][k] * y[k] for k in range(i)), sp.Integer(0))))
    x: list[sp.Expr] = [sp.Integer(0)] * n
    for i in range(n - 1, -1, -1):
        x[i] = t.let(y[i] * dinv[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), sp.Integer(0)))
    return x
