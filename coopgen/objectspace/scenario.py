"""The shipped two-arm scenario: a cell carries its box along a pose path (a lift of 0.2 m, a turn
of 90 degrees about the vertical, a set-down) under the adaptive, the robust and the
computed-torque law, as the paper's Section VII sets up its 3-DoF pair.

Uncertainty, as the paper's Section VII bounds the link masses and the load: the controllers' model
of each arm link is 10 % heavier than its URDF says (all ten of its parameters x 1.1, the same body
10 % denser) and of the box 50 % heavier (x 1.5): pi0, an upper corner like the paper's Table III.
The adaptive law starts there (the paper's start) and projects onto the box [0.9, 1.1] (arms),
[0.5, 1.5] (the box) of the true parameters; the robust law uses pi0 and rho = 0.15 (arms), 0.6
(the box) of the true parameters (|pi - pi0| = 0.1 and 0.5 of them); computed torque keeps pi0.
The true plant is the description's nominal parameters.

Gains (Lambda, K_D) per coordinate kind: translation (20 1/s, 200 N s/m), rotation (20 1/s,
20 N m s/rad; equal for the three axes, as the orientation term of V needs), postures (10 1/s,
5 N m s/rad). The internal wrench command squeezes the box with 20 N along its x axis (arm 1
pushes +x).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..control import NUMPY, AdaptiveController, ComputedTorqueController, RobustController
from .control import ObjectSpace
from .geometry import quaternion_matrix
from .reference import PosePath, lift_turn_set_down

if TYPE_CHECKING:
    from .model import CellModel

Array = NDArray[np.float64]
GUESS_ARMS, GUESS_OBJECT = 1.1, 1.5  # the controllers' model: the true parameters times these
ARM_BOX = (0.9, 1.1)  # the adaptive law's box for the arms' parameters, times the true ones
OBJECT_BOX = (0.5, 1.5)  # ... and for the box's
RHO_ARMS, RHO_OBJECT = 0.15, 0.6  # the robust law's bounds, as fractions of the true parameters
INTERNAL = (20.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # N, N m: the commanded internal wrench (object axes)
EPS = 0.01  # the robust law's boundary layer (units of Y^T sigma)
K_PI_ARMS, K_PI_OBJECT = 1.0, 0.05  # diagonal of K_pi: the box's parameters adapt fast


@dataclass(frozen=True)
class Parameters:
    """The scenario's parameter vectors, each over the cell's stacked parameters."""

    true: Array
    pi0: Array
    lower: Array
    upper: Array
    rho: Array
    kpi: Array


def gains(model: CellModel) -> tuple[Array, Array]:
    k = model.n - 6
    lam = np.array([20.0] * 3 + [20.0] * 3 + [10.0] * k)
    kd = np.array([200.0] * 3 + [20.0] * 3 + [5.0] * k)
    return lam, kd


def object_block(model: CellModel) -> slice:
    start, stop = model.cell.object.params
    return slice(start, stop)


def parameters(model: CellModel) -> Parameters:
    true = model.param_sets["nominal"].copy()
    box = object_block(model)

    def scaled(arms: float, obj: float) -> Array:
        out = true * arms
        out[box] = true[box] * obj
        return out

    a, b = scaled(ARM_BOX[0], OBJECT_BOX[0]), scaled(ARM_BOX[1], OBJECT_BOX[1])
    rho = np.abs(scaled(RHO_ARMS, RHO_OBJECT))
    kpi = np.full_like(true, K_PI_ARMS)
    kpi[box] = K_PI_OBJECT
    return Parameters(true, scaled(GUESS_ARMS, GUESS_OBJECT), np.minimum(a, b), np.maximum(a, b), rho, kpi)


def controllers(model: CellModel) -> dict[str, ObjectSpace]:
    """The three laws, in object space, with the scenario's gains and parameters."""
    lam, kd = gains(model)
    p = parameters(model)
    return {
        "adaptive": ObjectSpace(AdaptiveController(lam, kd, p.kpi, p.pi0, p.lower, p.upper)),
        "robust": ObjectSpace(RobustController(lam, kd, p.pi0, p.rho, EPS)),
        "computed_torque": ObjectSpace(ComputedTorqueController(lam, kd, p.pi0)),
    }


def demo_path(model: CellModel) -> PosePath:
    """Lift, turn, set down from the nominal pose."""
    x0 = model.x_nominal
    return lift_turn_set_down(x0[:3], quaternion_matrix(NUMPY, x0[3:7]))
