"""One run of a sweep, in whichever process executes it: the scenario of ``coopgen simulate``
(``SweepSpec``, its flags as plain values) with one sample's plant and gains, turned into one row
per controller. A process builds a scenario's model and joint reference once and keeps them for
every later run of it, so that a task carries only its samples."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control import Controller
from ..errors import InputError
from ..model import Model, load_model
from ..paper.reproduce import run_figures
from ..paper.scenario import CONTROLLERS, paper_controller, paper_path
from ..sim import Disturbances, SimulationDiverged, reference_times, simulate
from ..tasks.paths import QuinticTimeLaw, ToolPath, WaypointPath
from ..tasks.reference import JointReference, joint_reference
from .sampling import Sample

STATUS = ("complete", "diverged", "failed")


@dataclass(frozen=True)
class SweepSpec:
    """What every run of a sweep shares (``coopgen simulate``'s flags)."""

    system: str = "paper"
    backend: str = "casadi"
    controllers: tuple[str, ...] = ("adaptive",)
    path: str = "line"
    waypoints: tuple[tuple[float, ...], ...] | None = None
    duration: float = 3.0
    dt: float = 1e-4
    T: float = 2.0
    control_rate: float | None = None
    friction: float = 0.0
    payload: float = 0.0
    torque_disturbance: tuple[float, ...] | None = None  # (amplitude N m, frequency Hz)
    lam: tuple[float, ...] | None = None
    kd: tuple[float, ...] | None = None
    projection: bool = True
    norm_bound: bool = False
    error_bound: float = 0.5
    engine: str = "auto"


@dataclass(frozen=True)
class SineTorque:
    """d(t) = amplitude sin(2 pi frequency t) on every joint (``--torque-disturbance AMP,HZ``)."""

    amplitude: float
    frequency: float
    n: int

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return np.repeat((self.amplitude * np.sin(2 * np.pi * self.frequency * t))[:, None], self.n, axis=1)


@dataclass
class Scenario:
    model: Model
    reference: JointReference
    disturbances: Disturbances


_SCENARIOS: dict[SweepSpec, Scenario] = {}  # per process: built by its first run of a spec


def tool_path(spec: SweepSpec) -> ToolPath:
    if spec.waypoints is not None:
        return WaypointPath(np.array(spec.waypoints, dtype=float))
    return paper_path(spec.path)


def scenario(spec: SweepSpec) -> Scenario:
    """The model, the joint reference and the disturbances of ``spec``, built once per process."""
    if spec not in _SCENARIOS:
        model = load_model(spec.system, backend=spec.backend)
        grid = reference_times(spec.duration, spec.dt)[1]
        reference = joint_reference(model, tool_path(spec), grid, QuinticTimeLaw(spec.T))
        torque = None
        if spec.torque_disturbance:
            amp, hz = (list(spec.torque_disturbance) + [1.0])[:2]
            torque = SineTorque(float(amp), float(hz), model.n)
        dist = Disturbances(friction_percent=spec.friction, payload_mass=spec.payload, torque=torque)
        _SCENARIOS[spec] = Scenario(model, reference, dist)
    return _SCENARIOS[spec]


def controller(spec: SweepSpec, model: Model, kind: str, gains: tuple[tuple[str, Any], ...]) -> Controller:
    """The paper's ``kind`` for the spec's path, with the spec's and the grid point's gains (a grid
    gain a controller does not have, such as kpi for the robust law, leaves it as it is; one number
    stands for every entry of a vector gain)."""
    ctrl = paper_controller(model, kind, spec.path, spec.projection, spec.norm_bound)
    defaults = ctrl.bind(model)
    fields = {f.name for f in dataclasses.fields(ctrl)}
    changes: dict[str, Any] = {}
    if spec.lam is not None:
        changes["lam"] = list(spec.lam)
    if spec.kd is not None:
        changes["kd"] = list(spec.kd)
    for name, value in gains:
        if name in fields:
            size = np.size(getattr(defaults, name))
            changes[name] = [value[0]] * size if len(value) == 1 else list(value)
    return dataclasses.replace(ctrl, **changes)


def run_sample(spec: SweepSpec, sample: Sample) -> list[dict[str, Any]]:
    """One row per controller of the spec."""
    sc = scenario(spec)
    model = sc.model
    rows = []
    for kind in spec.controllers:
        row: dict[str, Any] = {"run": sample.index, "grid": sample.grid, "controller": kind}
        row |= {f"plant_{name}": x for name, x in zip(model.param_names, sample.plant)}
        figures, status, reason, t_end = None, "complete", "", spec.duration
        try:
            ctrl = controller(spec, model, kind, sample.gains)
            bound = ctrl.bind(model)
            row |= _vector("lam", bound.lam) | _vector("kd", bound.kd)
            for name, _ in sample.gains:
                if hasattr(bound, name):
                    row |= _vector(name, np.atleast_1d(getattr(bound, name)))
            log = simulate(
                model, sc.reference, ctrl, plant=np.array(sample.plant), duration=spec.duration, dt=spec.dt,
                control_rate=spec.control_rate, disturbances=sc.disturbances, error_bound=spec.error_bound,
                engine=spec.engine, arm_torques=False,
            )  # fmt: skip
            figures = run_figures(log)
        except SimulationDiverged as exc:
            status, reason, t_end = "diverged", str(exc), exc.t
        except ValueError as exc:  # an input the run refused (a gain out of range, ...)
            status, reason, t_end = "failed", str(exc), 0.0
        row |= {"status": status, "reason": reason, "t_end": float(t_end)}
        row |= _figures(figures, model.n)
        rows.append(row)
    return rows


def run_chunk(spec: SweepSpec, samples: list[Sample]) -> list[dict[str, Any]]:
    """Every row of ``samples`` (the unit of work an executor ships)."""
    return [row for sample in samples for row in run_sample(spec, sample)]


FIGURES = ("max_abs_error_deg", "rms_error_deg", "final_abs_error_deg", "max_abs_torque")


def _figures(figures: dict[str, Any] | None, n: int) -> dict[str, float]:
    """One column per joint and figure (NaN for a run that did not complete)."""
    out = {}
    for name in FIGURES:
        values = figures[name] if figures is not None else [math.nan] * n
        out |= {f"{name}_{j + 1}": float(v) for j, v in enumerate(values)}
    out["torque_variation"] = float(figures["torque_variation"]) if figures is not None else math.nan
    return out


def _vector(name: str, values: Any) -> dict[str, float]:
    return {f"{name}_{k + 1}": float(v) for k, v in enumerate(np.ravel(values))}


def check_spec(spec: SweepSpec) -> None:
    """Refuse what no run could do, before any is started."""
    unknown = [c for c in spec.controllers if c not in CONTROLLERS]
    if unknown or not spec.controllers:
        raise InputError(
            f"--controllers: expected some of {', '.join(CONTROLLERS)}, got {list(spec.controllers)}"
        )
