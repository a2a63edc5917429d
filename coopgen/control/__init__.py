"""The controllers: one class each (``adaptive``, ``robust``, ``computed_torque``), all through the
:class:`Controller` interface. :data:`CONTROLLERS` is the registry the command line, the engines,
the plots and the C emitter iterate; a new controller is one class here and one template block
(``derivation/emit/c/templates/controllers/<name>.c.jinja``)."""

from __future__ import annotations

from .adaptive import AdaptiveController, adaptive_law, adaptive_step
from .base import Controller, ControlOutput, Signal, resolve_parameters, tracking_errors
from .computed_torque import ComputedTorqueController
from .ops import CASADI, NUMPY
from .robust import RobustController, robust_law, robust_step, robust_ultimate_bound

CONTROLLERS: dict[str, type[Controller]] = {
    c.name: c for c in (AdaptiveController, RobustController, ComputedTorqueController)
}

__all__ = [
    "CASADI",
    "CONTROLLERS",
    "NUMPY",
    "AdaptiveController",
    "ComputedTorqueController",
    "ControlOutput",
    "Controller",
    "RobustController",
    "Signal",
    "adaptive_law",
    "adaptive_step",
    "resolve_parameters",
    "robust_law",
    "robust_step",
    "robust_ultimate_bound",
    "tracking_errors",
]
