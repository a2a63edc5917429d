"""Rotations of a description's fixed angles and joint axes, exact where the description is.

URDF's order throughout: R = Rz(yaw) Ry(pitch) Rx(roll).
"""

from __future__ import annotations

import math

import sympy as sp


def exact(x: float) -> sp.Expr:
    """A float as the exact decimal it was written as (0.4 -> 2/5), so identities stay exact."""
    return sp.Rational(repr(float(x)))


def rot_axis(axis: tuple[float, float, float], angle: sp.Expr) -> sp.Matrix:
    """Rodrigues' rotation about a unit axis."""
    k = sp.Matrix([exact(a) for a in axis])
    kx = skew(k)
    return sp.eye(3) + sp.sin(angle) * kx + (1 - sp.cos(angle)) * kx * kx


def _cos_sin(angle: float) -> tuple[sp.Expr, sp.Expr]:
    """cos and sin of a fixed angle: exact at multiples of 90 degrees (so a frame turned by pi stays
    exactly axis-aligned), floats otherwise. Symbolic sin(3/10) factors never combine and make the
    dynamics grow several-fold."""
    k = round(angle / (math.pi / 2))
    if abs(angle - k * math.pi / 2) < 1e-12:
        return sp.cos(k * sp.pi / 2), sp.sin(k * sp.pi / 2)
    return sp.Float(math.cos(angle)), sp.Float(math.sin(angle))


def rot_rpy(rpy: tuple[float, float, float]) -> sp.Matrix:
    (cr, sr), (cp, sp_), (cy, sy) = (_cos_sin(v) for v in rpy)
    rx = sp.Matrix([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = sp.Matrix([[cp, 0, sp_], [0, 1, 0], [-sp_, 0, cp]])
    rz = sp.Matrix([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz * ry * rx


def skew(v: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
