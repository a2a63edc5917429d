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

from ..arrays import as_scalar, show
from ..contract import FUNCTIONS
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
    regressor_name: str | None = "Y"  # the system function the regressor is (None: a given Function)
    error_bound: float = np.inf  # rad
    decimation: int = 1  # the log keeps every decimation-th step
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


def system_regressor(model: Model, name: str) -> ca.Function:
    """The system's function ``name`` if it has the regressor's signature (q, qd, v, a) -> Y."""
    spec = FUNCTIONS.get(name)
    if (
        spec is None
        or spec.inputs != FUNCTIONS["Y"].inputs
        or spec.outputs != ("Y",)
        or not model.backend.has(name)
    ):
        names = [f for f, sp in FUNCTIONS.items() if sp.outputs == ("Y",) and model.backend.has(f)]
        raise InputError(f"regressor {name!r}: {model.name!r} has the regressors {names}")
    return model.backend.casadi_function(name)


def setup_run(
    model: Model, ctrl: Controller, plant: str | ArrayLike, dist: Disturbances, regressor: Any,
    error_bound: float = np.inf, decimation: int = 1, saturate: bool = False,
) -> RunSetup:  # fmt: skip
    if not isinstance(dist, Disturbances):
        raise InputError(f"disturbances: expected a coopgen.sim.Disturbances, got {show(dist)}")
    if not isinstance(saturate, bool | np.bool_):
        raise InputError(f"saturate: expected True or False, got {show(saturate)}")
    plant_pi = resolve_parameters(model, plant, "plant")
    payload = as_scalar(dist.payload_mass, "payload_mass")
    if payload < 0:
        raise InputError(f"payload_mass: expected a finite mass >= 0 kg, got {dist.payload_mass!r}")
    if payload:
        plant_pi[payload_index(model)] += payload
    friction = as_scalar(dist.friction_percent, "friction_percent")
    speed = as_scalar(dist.friction_speed, "friction_speed")
    if not (0 <= friction <= 100 and speed > 0):
        raise InputError(
            f"friction_percent, friction_speed: expected 0..100 % and a speed > 0, "
            f"got {dist.friction_percent!r}, {dist.friction_speed!r}"
        )
    if not isinstance(ctrl, Controller):
        raise InputError(f"controller: expected a coopgen.control.Controller, got {type(ctrl).__name__}")
    if isinstance(decimation, bool) or not isinstance(decimation, int | np.integer) or decimation < 1:
        raise InputError(f"decimation: expected a whole number of steps >= 1, got {decimation!r}")
    name = "Y" if regressor is None else regressor if isinstance(regressor, str) else None
    return RunSetup(
        model=model,
        ctrl=ctrl.bind(model),
        plant_pi=plant_pi,
        friction=friction / 100.0,
        friction_speed=speed,
        regressor=_symbolic(system_regressor(model, name) if name is not None else regressor),
        regressor_name=name,
        error_bound=float(error_bound),
        decimation=int(decimation),
        effort=model.limits.effort if saturate else None,
    )
