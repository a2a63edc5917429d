"""A cell's scenario (``kind = "cell"``): two arms carry their object along a pose path under one
law in object space, on the cell's own model or on MuJoCo. The schema is ``schema.CELL``; the
default is the shipped two-arm scenario (``coopgen.objectspace.scenario``) written out as numbers,
so that every gain and parameter vector can be read and changed in the file::

    kind = "cell"
    system = "two-panda"
    controller = "adaptive"
    duration = 7.5
    dt = 0.001
    internal = [20.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # N, N m: the commanded squeeze (object axes)

    [plant]
    kind = "own"            # or "mujoco"
    parameters = "nominal"

    [path]
    kind = "lift_turn_set_down"
    lift = 0.2              # m
    turn_deg = 90.0         # about the vertical through the object's origin
    times = [2.0, 2.5, 2.0] # s: lift, turn, set down

    [adaptive]              # the law's fields, over the cell's n velocities and p parameters
    ...
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control import NUMPY
from ..errors import InputError
from ..objectspace import scenario as shipped
from ..objectspace.control import ObjectSpace
from ..objectspace.geometry import quaternion_matrix
from ..objectspace.reference import PosePath, lift_turn_set_down
from ..objectspace.simulate import CellLog, simulate_cell
from . import build
from .scenario import Scenario
from .schema import ScenarioError, field_error, shown

if TYPE_CHECKING:
    from ..objectspace.model import CellModel

HEADER = (
    "coopgen scenario of a cell: run it with `coopgen simulate FILE [--set key=value ...]`.\n"
    "The shipped two-arm case: the controllers' model 10 % heavier per arm link and 50 % for the\n"
    "object; the adaptive law's box [0.9, 1.1] and [0.5, 1.5] of the true parameters."
)
INTERNAL_GAIN = 100.0  # 1/s: MuJoCo's integral regulation of the internal wrench (10 ms)


def numbers(v: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(v, dtype=float).ravel()]


def cell_scenario(model: CellModel, system: str | None = None) -> Scenario:
    """The shipped two-arm scenario of ``model`` (``system``: how the file names the system)."""
    lam, kd = shipped.gains(model)
    p = shipped.parameters(model)
    gains = {"lam": numbers(lam), "kd": numbers(kd)}
    data: dict[str, Any] = {
        "kind": "cell",
        "system": system or model.name,
        "controller": "adaptive",
        "duration": 7.5,
        "dt": 1e-3,
        "internal": list(shipped.INTERNAL),
        "plant": {"kind": "own", "parameters": "nominal"},
        "path": {"kind": "lift_turn_set_down", "lift": 0.2, "turn_deg": 90.0, "times": [2.0, 2.5, 2.0]},
        "adaptive": {
            **gains,
            "kpi": numbers(p.kpi),
            "pi_hat0": numbers(p.pi0),
            "pi_lo": numbers(p.lower),
            "pi_hi": numbers(p.upper),
        },
        "robust": {**gains, "pi0": numbers(p.pi0), "rho": numbers(p.rho), "eps": shipped.EPS},
        "computed_torque": {**gains, "pi0": numbers(p.pi0)},
    }
    return Scenario(data, f"the default scenario of {model.name!r}", header=HEADER)


def pose_path(sc: Scenario, model: CellModel) -> PosePath:
    table = sc.table("path")
    times = table.get("times", [2.0, 2.5, 2.0])
    dt = float(sc.data["dt"])
    if len(times) != 3 or min(times) < dt:
        raise ScenarioError(
            f"{sc.source}: field 'path.times' = {shown(times)}: expected 3 durations (s) of at least "
            f"one step, dt = {dt:g} s"
        )
    x0 = model.x_nominal
    return lift_turn_set_down(
        x0[:3],
        quaternion_matrix(NUMPY, x0[3:7]),
        lift=float(table.get("lift", 0.2)),
        turn=np.radians(float(table.get("turn_deg", 90.0))),
        times=tuple(float(t) for t in times),
    )


def cell_controller(sc: Scenario, model: CellModel) -> ObjectSpace:
    ctrl = ObjectSpace(build.controller(sc, model))
    try:
        return ctrl.bind(model)
    except ValueError as exc:
        raise field_error(sc.source, sc.controller, sc.table(sc.controller), exc) from None


def internal(sc: Scenario) -> np.ndarray:
    value = sc.data.get("internal", [0.0] * 6)
    if len(value) != 6:
        raise ScenarioError(
            f"{sc.source}: field 'internal' = {shown(value)}: expected 6 numbers (N, N m in object axes)"
        )
    return np.asarray(value, dtype=float)


@dataclass
class CellRun:
    """A finished cell run: the scenario, the model, the log, the internal wrench measured at
    MuJoCo's welds (None on the own plant) and the wall-clock seconds."""

    scenario: Scenario
    model: CellModel
    log: CellLog
    measured: np.ndarray | None
    seconds: float

    @property
    def plant(self) -> str:
        return self.scenario.table("plant").get("kind", "own")


def run_cell_scenario(
    sc: Scenario,
    model: CellModel,
    engine: str = "auto",
    progress: Callable[[float], None] | None = None,
) -> CellRun:
    """Run a cell scenario on ``model`` (the system it names, loaded by the caller)."""
    ctrl = cell_controller(sc, model)
    path = pose_path(sc, model)
    y = internal(sc)
    plant = sc.table("plant")
    duration, dt = float(sc.data["duration"]), float(sc.data["dt"])
    t0 = time.perf_counter()
    if plant.get("kind", "own") == "mujoco":
        if plant.get("parameters", "nominal") != "nominal" or plant.get("scale", 1.0) != 1.0:
            raise ScenarioError(
                f"{sc.source}: field 'plant.parameters' = {shown(plant.get('parameters'))}: MuJoCo's plant "
                'is the URDFs\' bodies (the nominal parameters); give plant.kind = "own" to change them'
            )
        from ..objectspace.mujoco_loop import run_mujoco  # MuJoCo is optional

        gain = float(plant.get("internal_gain", INTERNAL_GAIN))
        log, measured = run_mujoco(model, path, ctrl, duration, dt, internal=y, internal_gain=gain)
        return CellRun(sc, model, log, measured, time.perf_counter() - t0)
    pi = build.plant_parameters(sc, model)
    try:
        log = simulate_cell(
            model, path, ctrl, pi, duration, dt, internal=y, progress=progress,
            sampled=bool(sc.data.get("sampled", False)), engine=engine,
        )  # fmt: skip
    except InputError as exc:
        raise ScenarioError(f"{sc.source}: {exc}") from None
    return CellRun(sc, model, log, None, time.perf_counter() - t0)
