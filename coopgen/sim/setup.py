"""What a run needs, checked and as numbers: the plant's parameters, the disturbances of
Section VII, the bound controller and the regressor it uses.

- Joint friction of ``friction_percent`` p: each joint loses p % of the magnitude of its commanded
  torque, against its motion, tau_f,i = -(p/100) |tau_i| tanh(q'_i / v_s) (a Coulomb-type loss
  scaled to the command, as the paper's "average loss of 3 % at each joint", smoothed below the
  speed v_s = ``friction_speed`` so that RK4 stays accurate). For "paper" the reduced torque is the
  sum over both arms, so a loss of p % at every arm joint is a loss of p % of the reduced torque.
- An extra payload of ``payload_mass`` kg at the object's centre of mass: the plant's object mass
  parameter grows by that much; the controller is not told.
- A torque disturbance signal d(t) added at the joints.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..control import Controller, resolve_parameters
from ..errors import InputError
from .log import Array

if TYPE_CHECKING:
    from ..model import Model


@dataclass
class Disturbances:
    """Section VII's unmodelled effects (see the module docstring for the friction law)."""

    friction_percent: float = 0.0
    friction_speed: float = 1e-2  # rad/s
    payload_mass: float = 0.0  # kg
    torque: Callable[[Array], Array] | None = None  # times (m,) -> torques (m, n), N m


@dataclass
class RunSetup:
    """Everything a run needs, validated, as numbers."""

    model: Model
    ctrl: Controller  # bound to the model
    plant_pi: Array
    friction: float  # fraction of the commanded torque
    friction_speed: float
    regressor: Any  # ca.Function (q, qd, v, a) -> Y, or a numeric callable (the Python engine)
    effort: Array | None = None  # with saturation: the joints' effort limits (inf where none)


def payload_index(model: Model) -> int:
    """Index of the parameter that is the object's mass (pi12 = m_o for "paper")."""
    coop = model.info.cooperative
    name = coop.object_mass_parameter if coop is not None else None
    if name is None:
        raise InputError(
            f"payload_mass: {model.name!r} carries no object, so it has no payload mass parameter"
        )
    return model.param_names.index(name)


def friction_torque(s: RunSetup, ops: Any, tau: Any, qd: Any) -> Any:
    return -s.friction * ops.fabs(tau) * ops.tanh(qd / s.friction_speed)


def applied_torque(s: RunSetup, ops: Any, tau: Any) -> Any:
    """The commanded torque as the joints deliver it: clipped to the effort limits when saturating."""
    if s.effort is None:
        return tau
    return ops.fmin(ops.fmax(tau, -s.effort), s.effort)


def _symbolic(f: Any) -> ca.Function:
    """A CasADi Function that SX graphs can call: an MX one is expanded to SX."""
    if not isinstance(f, ca.Function):
        raise InputError(f"regressor: expected a casadi.Function (q, qd, v, a) -> Y, got {type(f).__name__}")
    return f if f.is_a("SXFunction") else f.expand()


def setup_run(
    model: Model, ctrl: Controller, plant: str | ArrayLike, dist: Disturbances, regressor: Any,
    saturate: bool = False,
) -> RunSetup:  # fmt: skip
    plant_pi = resolve_parameters(model, plant, "plant")
    payload = float(dist.payload_mass)
    if not np.isfinite(payload) or payload < 0:
        raise InputError(f"payload_mass: expected a finite mass >= 0 kg, got {dist.payload_mass!r}")
    if payload:
        plant_pi[payload_index(model)] += payload
    friction, speed = float(dist.friction_percent), float(dist.friction_speed)
    if not (np.isfinite(friction) and 0 <= friction <= 100 and np.isfinite(speed) and speed > 0):
        raise InputError(
            f"friction_percent, friction_speed: expected 0..100 % and a speed > 0, "
            f"got {dist.friction_percent!r}, {dist.friction_speed!r}"
        )
    if not isinstance(ctrl, Controller):
        raise InputError(f"controller: expected a coopgen.control.Controller, got {type(ctrl).__name__}")
    return RunSetup(
        model=model,
        ctrl=ctrl.bind(model),
        plant_pi=plant_pi,
        friction=friction / 100.0,
        friction_speed=speed,
        regressor=_symbolic(regressor) if regressor is not None else model.backend.casadi_function("Y"),
        effort=model.limits.effort if saturate else None,
    )
