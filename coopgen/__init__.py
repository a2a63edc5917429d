"""coopgen runtime: evaluate the generated dynamics, regressors and controllers (no sympy).

The closed loop in one import: ``coopgen.simulate(model, path, controller)`` with a path of
``coopgen.tasks`` (joint waypoints, tool positions, tool poses), a controller of
``coopgen.control`` and the log it returns; or a scenario file (``coopgen.Scenario``)."""

from .control import CONTROLLERS, AdaptiveController, ComputedTorqueController, Controller, RobustController
from .model import Model, available_models, load_model
from .scenario import Scenario, ScenarioRun, default_scenario, run_scenario
from .sim import Disturbances, SimulationDiverged, SimulationLog, reference_times, simulate
from .tasks import (
    JointPath,
    JointReference,
    LinePath,
    PlannerOptions,
    PosePath,
    QuinticTimeLaw,
    SemicirclePath,
    TrajectoryError,
    WaypointPath,
    plan_reference,
)

__all__ = [
    "CONTROLLERS",
    "AdaptiveController",
    "ComputedTorqueController",
    "Controller",
    "Disturbances",
    "JointPath",
    "JointReference",
    "LinePath",
    "Model",
    "PlannerOptions",
    "PosePath",
    "QuinticTimeLaw",
    "RobustController",
    "Scenario",
    "ScenarioRun",
    "SemicirclePath",
    "SimulationDiverged",
    "SimulationLog",
    "TrajectoryError",
    "WaypointPath",
    "available_models",
    "default_scenario",
    "load_model",
    "plan_reference",
    "reference_times",
    "run_scenario",
    "simulate",
]
__version__ = "0.1.0"
