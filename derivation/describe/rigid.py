"""Rigid placements and rigid-body inertias in floating point: what merging the links that fixed
joints hold together needs (frames composed, masses, centres of mass and inertias combined).

Rotations of fixed angles come from :func:`rotations.rot_rpy`, so a 90-degree turn has exact zeros
here as it has in the derivation, and merged values carry no 1e-17 residue of cos(pi/2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .rotations import rot_rpy


def rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), as the derivation builds it."""
    return np.array(rot_rpy(rpy).evalf(), dtype=float)


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """The URDF roll, pitch, yaw of a rotation matrix, accurate also near pitch = +-90 degrees.

    Yaw and pitch come from the first column as usual; roll is then read off
    (Rz(yaw) Ry(pitch))^T R. Near pitch = +-90 degrees yaw is poorly determined, but so is its
    effect: roll absorbs it, and the three angles rebuild R to rounding error.
    """
    yaw = math.atan2(R[1, 0], R[0, 0])
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    m = (rz @ ry).T @ R
    roll = math.atan2(m[2, 1], m[2, 2])
    return (roll + 0.0, pitch + 0.0, yaw + 0.0)  # + 0.0 turns -0.0 into 0.0


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation about a unit axis."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


@dataclass(frozen=True)
class Placement:
    """x_outer = R x_inner + p: where an inner frame sits in an outer one."""

    R: np.ndarray
    p: np.ndarray

    @staticmethod
    def identity() -> Placement:
        return Placement(np.eye(3), np.zeros(3))

    @staticmethod
    def of(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> Placement:
        return Placement(rpy_matrix(rpy), np.array(xyz, dtype=float))

    def then(self, inner: Placement) -> Placement:
        """This placement followed by ``inner``, given in this one's frame."""
        return Placement(self.R @ inner.R, self.p + self.R @ inner.p)

    def is_identity(self) -> bool:
        return bool(np.array_equal(self.R, np.eye(3)) and not self.p.any())


@dataclass(frozen=True)
class Body:
    """A rigid body's mass (kg), centre of mass (m) and inertia about it (kg m^2), in one frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    @staticmethod
    def empty() -> Body:
        return Body(0.0, np.zeros(3), np.zeros((3, 3)))

    def moved(self, placement: Placement) -> Body:
        """The same body, expressed in the outer frame of ``placement``."""
        R = placement.R
        return Body(self.mass, placement.p + R @ self.com, R @ self.inertia @ R.T)

    def __add__(self, other: Body) -> Body:
        """Two bodies joined rigidly (both in the same frame): the parallel axis theorem."""
        mass = self.mass + other.mass
        if other.mass == 0:  # keeps a single link's centre of mass as the file gives it
            com = self.com
        elif self.mass == 0:
            com = other.com
        else:
            com = (self.mass * self.com + other.mass * other.com) / mass
        inertia = self.inertia + other.inertia
        for part in (self, other):
            d = part.com - com
            inertia = inertia + part.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
        return Body(mass, com, inertia)

    def about_axis(self, point: np.ndarray, axis: np.ndarray) -> float:
        """The moment of inertia about the line through ``point`` along the unit ``axis``."""
        d = self.com - point
        d_perp = d - float(d @ axis) * axis
        return float(axis @ self.inertia @ axis) + self.mass * float(d_perp @ d_perp)


def cleaned(values: np.ndarray) -> np.ndarray:
    """Entries below 1e-14 of the largest one set to exact zero: residue of rotations by angles
    that are not multiples of 90 degrees, which would otherwise enter the derivation as terms."""
    scale = float(np.abs(values).max()) if values.size else 0.0
    out = np.where(np.abs(values) <= 1e-14 * scale, 0.0, values)
    return out + 0.0
