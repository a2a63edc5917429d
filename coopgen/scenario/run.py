"""Running a scenario: build the model, the controller and the reference, run the closed loop."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..sim import ERROR_BOUND, SimulationLog, reference_times, simulate
from ..tasks.reference import JointReference
from . import build
from .scenario import Scenario

if TYPE_CHECKING:
    from ..model import Model


@dataclass
class ScenarioRun:
    """A finished run: the scenario, the model, the planned reference (on the RK4 grid, half
    steps included), the log, the planner's notes and the wall-clock seconds."""

    scenario: Scenario
    model: Model
    reference: JointReference
    log: SimulationLog
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0


def prepare(
    sc: Scenario, model: Model | None = None, backend: str = "casadi"
) -> tuple[Model, JointReference]:
    """The model (on ``backend`` unless given) and the planned reference of ``sc`` (refused paths
    raise before any run)."""
    model = model or build.load_system(sc, backend)
    _, grid = reference_times(float(sc.data["duration"]), float(sc.data["dt"]))
    return model, build.reference(sc, model, grid)


def run_scenario(
    sc: Scenario,
    progress: Callable[[float], None] | None = None,
    engine: str = "auto",
    model: Model | None = None,
    reference: JointReference | None = None,
) -> ScenarioRun:
    """Run ``sc``; ``model`` and ``reference`` may be given to skip loading and planning. Raises
    ``SimulationDiverged`` (with the log so far) when the run fails."""
    t0 = time.perf_counter()
    if model is None or reference is None:
        model, reference = prepare(sc, model)
    ctrl = build.controller(sc, model)
    log = simulate(
        model,
        reference,
        ctrl,
        plant=build.plant_parameters(sc, model),
        duration=float(sc.data["duration"]),
        dt=float(sc.data["dt"]),
        control_rate=sc.data.get("control_rate"),
        disturbances=build.disturbances(sc, model),
        error_bound=float(sc.data.get("error_bound", ERROR_BOUND)),
        engine=engine,
        progress=progress,
        saturate=bool(sc.data.get("saturate", False)),
    )
    log.path = build.path_name(sc)
    notes = list(getattr(reference, "notes", []))
    return ScenarioRun(sc, model, reference, log, notes, time.perf_counter() - t0)
