"""Forward dynamics by the articulated-body algorithm (Featherstone), on a tape: the alternative to
H's LDL^T factor that ``recursive_forms`` weighs by operation count.

Body coordinates and [v; w] order as in ``spatial.py``. An articulated inertia is a symmetric 6 x 6
matrix [[A, B], [B^T, C]] kept as its blocks; carried to the parent through X (parent -> child
motion transform, X m = [R^T (v + w x p); R^T w]) it becomes, with A' = R A R^T, B' = R B R^T,
C' = R C R^T and P = skew(p),

    X^T M X = [[A', B' - A' P], [P A' + B'^T, C' + P B' - B'^T P - P A' P]].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from .spatial import (
    Joint,
    Mat,
    Motion,
    Vec,
    add,
    cross_force,
    cross_motion,
    inertia_times,
    matmul,
    rotational,
)
from .tape import Tape

ZERO3: Vec = [sp.Integer(0)] * 3


def _transpose(M: Mat) -> Mat:
    return [[M[j][i] for j in range(3)] for i in range(3)]


def _skew(p: Vec) -> Mat:
    z = sp.Integer(0)
    return [[z, -p[2], p[1]], [p[2], z, -p[0]], [-p[1], p[0], z]]


def _combine(t: Tape, *terms: tuple[int, Mat]) -> Mat:
    return [[t.let(sp.Add(*[k * M[i][j] for k, M in terms])) for j in range(3)] for i in range(3)]


def _rotate(t: Tape, R: Mat, M: Mat, symmetric: bool) -> Mat:
    """R M R^T (only the upper triangle computed when M is symmetric)."""
    RM = matmul(t, R, M)
    out = [[sp.Integer(0)] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(i if symmetric else 0, 3):
            out[i][j] = t.dot(RM[i], R[j])
            if symmetric:
                out[j][i] = out[i][j]
    return out


@dataclass
class Articulated:
    A: Mat  # linear-linear (symmetric)
    B: Mat  # linear-angular
    C: Mat  # angular-angular (symmetric)

    @classmethod
    def of(cls, p: Sequence[sp.Expr]) -> Articulated:
        m, h = p[0], list(p[1:4])
        z = sp.Integer(0)
        return cls([[m, z, z], [z, m, z], [z, z, m]], _transpose(_skew(h)), rotational(list(p)))

    def times(self, t: Tape, x: Motion) -> Motion:
        v, w = x[:3], x[3:]
        Bt = _transpose(self.B)
        lin = [
            t.let(sp.Add(*[self.A[i][k] * v[k] + self.B[i][k] * w[k] for k in range(3)])) for i in range(3)
        ]
        ang = [t.let(sp.Add(*[Bt[i][k] * v[k] + self.C[i][k] * w[k] for k in range(3)])) for i in range(3)]
        return lin + ang

    def to_parent(self, t: Tape, J: Joint) -> Articulated:
        A, B, C = (_rotate(t, J.R, M, sym) for M, sym in ((self.A, True), (self.B, False), (self.C, True)))
        P = _skew(J.p)
        AP, PA = matmul(t, A, P), matmul(t, P, A)
        PB, BtP = matmul(t, P, B), matmul(t, _transpose(B), P)
        PAP = matmul(t, PA, P)
        return Articulated(
            A, _combine(t, (1, B), (-1, AP)), _combine(t, (1, C), (1, PB), (-1, BtP), (-1, PAP))
        )

    def minus_outer(self, t: Tape, U: Motion, k: sp.Expr) -> Articulated:
        """M - k U U^T."""

        def block(M, a, b, sym):
            out = [[sp.Integer(0)] * 3 for _ in range(3)]
            for i in range(3):
                for j in range(i if sym else 0, 3):
                    out[i][j] = t.let(M[i][j] - k * U[a + i] * U[b + j])
                    if sym:
                        out[j][i] = out[i][j]
            return out

        return Articulated(block(self.A, 0, 0, True), block(self.B, 0, 3, False), block(self.C, 3, 3, True))

    def plus(self, t: Tape, other: Articulated) -> Articulated:
        return Articulated(
            *(
                _combine(t, (1, X), (1, Y))
                for X, Y in ((self.A, other.A), (self.B, other.B), (self.C, other.C))
            )
        )


def forward_dynamics_aba(
    t: Tape,
    joints: Sequence[Joint],
    params: Sequence[Sequence[sp.Expr]],
    qd: Sequence[sp.Expr],
    tau: Sequence[sp.Expr],
    g: sp.Expr,
) -> list[sp.Expr]:
    n = len(joints)
    vel, bias, inert, force = [], [], [], []
    prev = [sp.Integer(0)] * 6
    for J, r, p in zip(joints, qd, params):
        v = add(t, J.to_child(t, prev), J.motion(r))
        vel.append(v)
        bias.append(cross_motion(t, v, J.motion(r)))
        inert.append(Articulated.of(p))
        force.append(cross_force(t, v, inertia_times(t, p, v)))
        prev = v
    U, dinv, u = [None] * n, [sp.Integer(0)] * n, [sp.Integer(0)] * n
    for i in range(n - 1, -1, -1):
        J = joints[i]
        U[i] = inert[i].times(t, J.motion(sp.Integer(1)))
        dinv[i] = t.let(1 / J.project(t, U[i]))
        u[i] = t.let(tau[i] - J.project(t, force[i]))
        if i == 0:
            break
        Ia = inert[i].minus_outer(t, U[i], dinv[i])
        pa = add(t, force[i], Ia.times(t, bias[i]), [t.let(x * u[i] * dinv[i]) for x in U[i]])
        inert[i - 1] = inert[i - 1].plus(t, Ia.to_parent(t, J))
        force[i - 1] = add(t, force[i - 1], J.to_parent(t, pa))
    qdd: list[sp.Expr] = []
    acc = [sp.Integer(0), sp.Integer(0), g] + [sp.Integer(0)] * 3
    for i, J in enumerate(joints):
        a = add(t, J.to_child(t, acc), bias[i])
        qdd.append(t.let((u[i] - t.dot(U[i], a)) * dinv[i]))
        acc = add(t, a, J.motion(qdd[i]))
    return qdd
