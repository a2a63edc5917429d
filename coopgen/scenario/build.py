"""From a scenario's data to the objects a run uses: the model, the controller, the plant's
parameters, the disturbances and the joint reference. Each value is checked by the object that
uses it; a refusal comes back as a field error naming the file, the field and the value."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control import CONTROLLERS, Controller, resolve_parameters
from ..errors import CELL_REFUSAL
from ..sim import Disturbances
from ..tasks.joint_paths import JointPath, joint_path_reference
from ..tasks.paths import LinePath, QuinticTimeLaw, SemicirclePath, ToolPath, WaypointPath
from ..tasks.planner import PlannerOptions, plan_reference
from ..tasks.pose import PosePath
from ..tasks.reference import JointReference, TrajectoryError
from .scenario import Scenario
from .schema import ScenarioError, field_error, shown

if TYPE_CHECKING:
    from ..model import Model

Array = np.ndarray


def load_system(sc: Scenario, backend: str = "casadi") -> Model:
    from ..model import load_model

    try:
        model = load_model(sc.system_reference(), backend=backend)
    except ValueError as exc:
        raise ScenarioError(f"{sc.source}: field 'system' = {sc.data['system']!r}: {exc}") from None
    cell = sc.data.get("kind") == "cell"
    if model.kind == "cell" and not cell:
        why = CELL_REFUSAL.format(name=model.name)
        raise ScenarioError(f"{sc.source}: field 'system' = {sc.data['system']!r}: {why}")
    if cell and model.kind != "cell":
        why = f"{model.name!r} is not a cell (two arms holding one object) but of kind {model.kind!r}"
        raise ScenarioError(f"{sc.source}: field 'system' = {sc.data['system']!r}: {why}")
    return model


def controller(sc: Scenario, model: Model, kind: str | None = None) -> Controller:
    """The scenario's controller (or ``kind``'s table), bound to ``model``."""
    kind = kind or sc.controller
    table = sc.table(kind)
    if not table:
        raise ScenarioError(f"{sc.source}: the scenario has no [{kind}] table of its gains")
    cls = CONTROLLERS[kind]
    for f in dataclasses.fields(cls):
        if f.default is dataclasses.MISSING and f.name not in table:
            raise ScenarioError(f"{sc.source}: field '{kind}.{f.name}' is missing (the {kind} law needs it)")
    try:
        return cls(**table).bind(model)
    except ValueError as exc:
        raise field_error(sc.source, kind, table, exc) from None


def plant_parameters(sc: Scenario, model: Model) -> Array:
    """The true parameters: ``plant.parameters`` (a set or numbers) times ``plant.scale``."""
    table = sc.table("plant")
    value = table.get("parameters", "nominal")
    try:
        pi = resolve_parameters(model, value, "parameters")
    except ValueError as exc:
        raise field_error(sc.source, "plant", {"parameters": value}, exc) from None
    scale = np.asarray(table.get("scale", 1.0), dtype=float)
    if scale.ndim and scale.shape != (model.n_params,):
        raise ScenarioError(
            f"{sc.source}: field 'plant.scale' = {shown(table['scale'])}: expected one number or "
            f"{model.n_params} (one per parameter of {model.name!r})"
        )
    return pi * scale


def disturbances(sc: Scenario, model: Model) -> Disturbances:
    table = sc.table("disturbances")
    amp = float(table.get("torque_amplitude", 0.0))
    hz = float(table.get("torque_frequency", 1.0))
    torque = None
    if amp:

        def torque(t: Array) -> Array:
            return np.repeat((amp * np.sin(2 * np.pi * hz * t))[:, None], model.n, axis=1)

    return Disturbances(
        friction_percent=float(table.get("friction_percent", 0.0)),
        friction_speed=float(table.get("friction_speed", 1e-2)),
        payload_mass=float(table.get("payload_mass", 0.0)),
        torque=torque,
    )


def reference(sc: Scenario, model: Model, grid: Array) -> JointReference:
    """The joint reference on the run's grid: planned from the path (task paths), or the joint
    path itself. A path the arm cannot follow raises :class:`TrajectoryError` (time and point)."""
    p = sc.table("path")
    source = sc.source
    if p["kind"] == "joint":
        _need(source, p, "points")
        try:
            path = JointPath(np.asarray(p["points"]), _opt(p, "times"), p.get("segment", 2.0))
        except ValueError as exc:
            raise field_error(source, "path", p, exc) from None
        try:
            return joint_path_reference(model, path, grid)
        except TrajectoryError:
            raise
        except ValueError as exc:
            raise ScenarioError(f"{source}: field 'path.points' = {shown(p['points'])}: {exc}") from None
    q_start = _joints(source, p, "q_start", model)
    posture = _joints(source, p, "posture", model)
    task = task_path(sc, model, q_start)
    try:
        options = PlannerOptions(**sc.table("path.planner"))
    except ValueError as exc:
        raise field_error(source, "path.planner", sc.table("path.planner"), exc) from None
    law = QuinticTimeLaw(float(p.get("T", 2.0)))
    return plan_reference(model, task, grid, law, q_start, posture, options)


def task_path(sc: Scenario, model: Model, q_start: Array | None) -> ToolPath | PosePath:
    """The tool path of a line, semicircle or waypoints scenario, with its orientation task."""
    p, source = sc.table("path"), sc.source
    kind = p["kind"]
    offset = np.zeros(3)
    if p.get("relative", False):
        if q_start is None:
            raise ScenarioError(f"{source}: field 'path.relative' = true: needs 'path.q_start' to start from")
        offset = model.tool_position(q_start)
    try:
        if kind == "waypoints":
            _need(source, p, "points")
            position: ToolPath = WaypointPath(np.asarray(p["points"], dtype=float) + offset)
        else:
            _need(source, p, "p1")
            _need(source, p, "p2")
            a, b = np.asarray(p["p1"], dtype=float) + offset, np.asarray(p["p2"], dtype=float) + offset
            position = (
                LinePath(a, b) if kind == "line" else SemicirclePath(a, b, p.get("up", (0.0, 0.0, 1.0)))
            )
    except ValueError as exc:
        raise field_error(source, "path", p, exc) from None
    orientation = p.get("orientation", "free")
    if orientation == "free":
        if "rotation" in p:
            raise ScenarioError(
                f"{source}: field 'path.rotation' = {shown(p['rotation'])}: only with orientation = 'turn'"
            )
        return position
    if orientation == "hold":
        return PosePath(position, np.zeros(3), name=f"{kind} pose")
    _need(source, p, "rotation")
    try:
        return PosePath(position, np.asarray(p["rotation"], dtype=float), name=f"{kind} pose")
    except ValueError as exc:
        raise field_error(source, "path", p, exc) from None


def path_name(sc: Scenario) -> str:
    p = sc.table("path")
    return (
        p["kind"] if p.get("orientation", "free") == "free" or p["kind"] == "joint" else f"{p['kind']} pose"
    )


def _need(source: str, table: dict[str, Any], key: str) -> None:
    if key not in table:
        raise ScenarioError(
            f"{source}: field 'path.{key}' is missing (path.kind = {table['kind']!r} needs it)"
        )


def _opt(table: dict[str, Any], key: str) -> Any:
    return None if key not in table else np.asarray(table[key], dtype=float)


def _joints(source: str, table: dict[str, Any], key: str, model: Model) -> Array | None:
    if key not in table:
        return None
    q = np.asarray(table[key], dtype=float)
    if q.shape != (model.n,):
        raise ScenarioError(
            f"{source}: field 'path.{key}' = {shown(table[key])}: expected {model.n} joint values "
            f"(one per joint of {model.name!r})"
        )
    return q
