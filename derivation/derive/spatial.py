"""Spatial algebra on a tape, in body coordinates and Pinocchio's order: a motion is [v; w] (the
linear velocity of the frame origin, then the angular velocity), a force is [f; n] (force, then
moment about the frame origin), a body's inertia is its ten standard parameters
(m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz) about the frame origin.

Every component is one tape value, so the zeros and ones of a description fold away and a
transform costs only what its non-trivial entries cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..describe.rotations import exact, rot_axis, rot_rpy
from .tape import Tape, number

Vec = list[sp.Expr]  # 3 entries
Mat = list[list[sp.Expr]]  # 3 x 3
Motion = list[sp.Expr]  # 6 entries, [v; w]
Force = list[sp.Expr]  # 6 entries, [f; n]


def cross(t: Tape, a: Vec, b: Vec) -> Vec:
    return [
        t.let(a[1] * b[2] - a[2] * b[1]),
        t.let(a[2] * b[0] - a[0] * b[2]),
        t.let(a[0] * b[1] - a[1] * b[0]),
    ]


def add(t: Tape, *vs: list[sp.Expr]) -> list[sp.Expr]:
    return [t.let(sp.Add(*xs)) for xs in zip(*vs)]


def scale(t: Tape, k: sp.Expr, v: list[sp.Expr]) -> list[sp.Expr]:
    return [t.let(k * x) for x in v]


def matvec(t: Tape, R: Mat, v: Vec) -> Vec:
    return [t.dot(R[i], v) for i in range(3)]


def tmatvec(t: Tape, R: Mat, v: Vec) -> Vec:
    """R^T v."""
    return [t.dot([R[0][i], R[1][i], R[2][i]], v) for i in range(3)]


def matmul(t: Tape, A: Mat, B: Mat) -> Mat:
    return [[t.dot(A[i], [B[0][j], B[1][j], B[2][j]]) for j in range(3)] for i in range(3)]


def dot(t: Tape, a: list[sp.Expr], b: list[sp.Expr]) -> sp.Expr:
    return t.dot(a, b)


# --- joints -------------------------------------------------------------------------------------
@dataclass
class Joint:
    """One joint: R (parent <- child) and p (the child's origin in the parent frame) as tape values,
    the unit axis in the child frame (numbers) and the joint type."""

    kind: str  # "revolute" or "prismatic"
    axis: Vec
    R: Mat
    p: Vec

    def motion(self, rate: sp.Expr) -> Motion:
        """S rate: the joint's own motion."""
        k = [x * rate for x in self.axis]
        zero = [sp.Integer(0)] * 3
        return zero + k if self.kind == "revolute" else k + zero

    def project(self, t: Tape, f: Force) -> sp.Expr:
        """S^T f: the joint's share of a force (a torque or a force along the axis)."""
        part = f[3:] if self.kind == "revolute" else f[:3]
        return t.dot(self.axis, part)

    def to_child(self, t: Tape, m: Motion) -> Motion:
        """A motion of the parent frame seen in the child frame."""
        v, w = m[:3], m[3:]
        vo = add(t, v, cross(t, w, self.p))  # the child origin's velocity, parent coordinates
        return tmatvec(t, self.R, vo) + tmatvec(t, self.R, w)

    def to_parent(self, t: Tape, f: Force) -> Force:
        """A force on the child, as a force and moment about the parent's origin."""
        fp = matvec(t, self.R, f[:3])
        n = add(t, matvec(t, self.R, f[3:]), cross(t, self.p, fp))
        return fp + n


def fixed_rotation(rpy: tuple[float, float, float]) -> Mat:
    R = rot_rpy(rpy)
    return [[number(R[i, j]) for j in range(3)] for i in range(3)]


def joint(t: Tape, i: int, kind: str, origin: Vec, rpy, axis_values, q: sp.Symbol) -> Joint:
    """Joint i of a chain: its frame is the parent's translated by ``origin``, turned by the fixed
    ``rpy`` (URDF order), then moved by q about (revolute) or along (prismatic) ``axis``."""
    E = fixed_rotation(rpy)
    axis = [exact(a) for a in axis_values]
    origin = [t.let(x) for x in origin]
    if kind == "revolute":
        s, c = t.angle(i)
        th = sp.Symbol("theta")
        Rj = rot_axis(tuple(axis_values), th).xreplace({sp.sin(th): s, sp.cos(th): c})
        Rj = [[t.let(sp.expand(Rj[a, b])) for b in range(3)] for a in range(3)]
        return Joint(kind, axis, matmul(t, E, Rj), origin)
    if kind == "prismatic":
        shift = matvec(t, E, [a * q for a in axis])
        return Joint(kind, axis, E, add(t, origin, shift))
    raise ValueError(f"joint {i}: unknown joint type {kind!r}")


# --- motions, forces, inertias --------------------------------------------------------------
def cross_motion(t: Tape, a: Motion, b: Motion) -> Motion:
    """a x b of two motions."""
    return add(t, cross(t, a[3:], b[:3]), cross(t, a[:3], b[3:])) + cross(t, a[3:], b[3:])


def cross_force(t: Tape, a: Motion, f: Force) -> Force:
    """a x* f: the rate of change of a force carried by the motion a."""
    return cross(t, a[3:], f[:3]) + add(t, cross(t, a[:3], f[:3]), cross(t, a[3:], f[3:]))


def rotational(p: list[sp.Expr]) -> Mat:
    """The rotational inertia about the frame origin from the ten standard parameters."""
    _, _, _, _, ixx, ixy, iyy, ixz, iyz, izz = p
    return [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]


def inertia_times(t: Tape, p: list[sp.Expr], m: Motion) -> Force:
    """The momentum I m of a body with standard parameters p moving with m."""
    mass, h = p[0], p[1:4]
    v, w = m[:3], m[3:]
    lin = add(t, scale(t, mass, v), cross(t, w, h))  # m v - h x w
    ang = add(t, cross(t, h, v), matvec(t, rotational(p), w))
    return lin + ang


def inertia_to_parent(t: Tape, J: Joint, p: list[sp.Expr]) -> list[sp.Expr]:
    """The standard parameters of a child body about the parent's origin, in parent axes:
    rotate (h -> R h, I -> R I R^T), then shift the reference point to the parent's origin
    (I' = I_r + 2 (p.h_r) 1 - h_r p^T - p h_r^T + m (|p|^2 1 - p p^T))."""
    m, h = p[0], p[1:4]
    hr = matvec(t, J.R, h)
    RI = matmul(t, J.R, rotational(p))
    Ir = [[t.dot(RI[a], J.R[b]) for b in range(3)] for a in range(3)]
    d = J.p
    ph = t.dot(d, hr)
    pp = t.dot(d, d)
    out = {}
    for a, b in ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)):
        diag = 2 * ph + m * pp if a == b else 0
        out[a, b] = t.let(Ir[a][b] + diag - hr[a] * d[b] - d[a] * hr[b] - m * d[a] * d[b])
    hp = add(t, hr, scale(t, m, d))
    return [m, *hp, out[0, 0], out[0, 1], out[1, 1], out[0, 2], out[1, 2], out[2, 2]]
