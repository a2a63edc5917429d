"""The schema of ``model.json``: what the derivation records about a system, parsed once into typed
objects. Every key is declared here; an unknown, missing or mistyped key is a :class:`SchemaError`
naming the file and the key, so a stale or foreign ``model.json`` fails at load, not deep inside a
computation. ``FORMAT`` is bumped whenever the schema changes.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

FORMAT = 3


class SchemaError(ValueError):
    """A ``model.json`` that does not follow this schema."""


@dataclass(frozen=True)
class BaseParameterInfo:
    expressions: list[str]
    independent: list[str]
    zero_columns: list[str]
    rank: int


@dataclass(frozen=True)
class OperationCount:
    instructions: int
    nodes: int


@dataclass(frozen=True)
class CInfo:
    prefix: str
    form: str  # "sympy" | "casadi"
    header: str  # relative to the generated root
    source: str
    operations: dict[str, dict[str, int]]


@dataclass(frozen=True)
class JointInfo:
    name: str
    type: str  # "revolute" | "prismatic"
    lower: float | None  # rad or m; None: no limit
    upper: float | None
    velocity: float | None  # rad/s or m/s
    effort: float | None  # N m or N


@dataclass(frozen=True)
class IkBranch:
    joint: int
    sign: int


@dataclass(frozen=True)
class GraspInfo:
    type: str  # "rigid" | "point"
    at: list[float]


@dataclass(frozen=True)
class ArmInfo:
    name: str
    system: str
    description: str
    n_joints: int
    base_origin: list[float]
    base_yaw: float
    grasp: GraspInfo
    q_nominal: list[float]
    joints: str  # "reduced coordinates" | "identity" | "inverse kinematics"


@dataclass(frozen=True)
class ObjectInfo:
    mass: float
    com: list[float]
    inertia: dict[str, float]
    motion: str
    nominal_origin: list[float]


@dataclass(frozen=True)
class FrictionInfo:
    mu: float
    squeeze_to_hold_N: float


@dataclass(frozen=True)
class CooperativeInfo:
    frame: str
    arms: list[ArmInfo]
    object: ObjectInfo
    sharing: str  # "equal" | "minimum-norm"
    squeeze: str | None
    object_mass_parameter: str | None  # the parameter that is the object's mass (payload runs)
    friction: FrictionInfo | None = None


@dataclass(frozen=True)
class CellGraspInfo:
    type: str  # "rigid" | "point"
    at: list[float]  # the tool frame's origin in the object frame
    rpy: list[float]  # the tool frame's orientation in the object frame


@dataclass(frozen=True)
class CellArmInfo:
    name: str
    system: str  # the arm's own name (its description's)
    source: str  # the arm's description, as the cell file names it
    joints: list[JointInfo]
    base_origin: list[float]
    base_yaw: float
    grasp: CellGraspInfo
    q_nominal: list[float]
    posture: list[str]  # joints that are coordinates of the cell
    params: list[int]  # [start, stop) of the arm's parameters in pi
    urdf: str  # "package:file" of the arm's URDF when an installed package ships it, else ""
    tip: str  # the URDF link that is the tool frame ("" for an arm description)
    locks: dict[str, float]  # the URDF joints held fixed


@dataclass(frozen=True)
class CellObjectInfo:
    mass: float
    com: list[float]
    inertia: dict[str, float]  # about the CoM, object axes
    nominal_origin: list[float]
    nominal_rpy: list[float]
    params: list[int]  # [start, stop) of the object's ten standard parameters in pi


@dataclass(frozen=True)
class CellInfo:
    """A cell: coordinates x (object position, quaternion (x, y, z, w), posture joints), velocity
    xi (the object's twist in world axes, posture rates), grasp wrench entries and the parts."""

    configuration: list[str]  # names of x's entries
    velocity: list[str]  # names of xi's entries
    x_nominal: list[float]
    n_wrench: int
    arms: list[CellArmInfo]
    object: CellObjectInfo
    ik: dict[str, int]  # the inverse-kinematics program: stages, steps, final_steps


@dataclass(frozen=True)
class SystemInfo:
    """Everything ``model.json`` holds about one generated system."""

    format: int
    name: str
    kind: str  # "arm" | "cooperative" | "cell"
    source: str  # the description, as generation named it
    source_sha256: str
    n_joints: int
    joints: list[JointInfo]
    gravity: float
    param_names: list[str]
    param_sets: dict[str, list[float]]
    base_parameters: BaseParameterInfo
    functions: dict[str, OperationCount]
    c: CInfo
    ik_branch: IkBranch | None = None
    cooperative: CooperativeInfo | None = None
    cell: CellInfo | None = None

    @property
    def arm_sizes(self) -> list[int]:
        if self.cell is not None:
            return [len(a.joints) for a in self.cell.arms]
        return [a.n_joints for a in self.cooperative.arms] if self.cooperative else [self.n_joints]

    @property
    def sizes(self) -> dict[str, int]:
        """The contract's dimensions (coopgen.contract): n, p, m, and a cell's nx and nw."""
        out = {"n": self.n_joints, "p": len(self.param_names), "m": sum(self.arm_sizes)}
        out["nx"] = len(self.cell.configuration) if self.cell else self.n_joints
        out["nw"] = self.cell.n_wrench if self.cell else 0
        return out


def _parse(tp: Any, value: Any, where: str) -> Any:
    """``value`` checked against the type ``tp`` (dataclasses, lists, dicts, optionals, scalars)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(tp)
        if value is None and type(None) in options:
            return None
        (inner,) = [t for t in options if t is not type(None)]
        return _parse(inner, value, where)
    if dataclasses.is_dataclass(tp):
        return parse_dataclass(tp, value, where)
    if origin is list:
        if not isinstance(value, list):
            raise SchemaError(f"{where}: expected a list, got {type(value).__name__}")
        (inner,) = typing.get_args(tp)
        return [_parse(inner, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise SchemaError(f"{where}: expected a table, got {type(value).__name__}")
        _, inner = typing.get_args(tp)
        return {str(k): _parse(inner, v, f"{where}.{k}") for k, v in value.items()}
    if tp is Any:
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SchemaError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp in (int, str, bool):
        if type(value) is not tp:
            raise SchemaError(f"{where}: expected {tp.__name__}, got {value!r}")
        return value
    raise SchemaError(f"{where}: unsupported schema type {tp!r}")


def parse_dataclass(cls: type, data: Any, where: str) -> Any:
    """An instance of the dataclass ``cls`` from a JSON table; unknown and missing keys are errors."""
    if not isinstance(data, dict):
        raise SchemaError(f"{where}: expected a table, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise SchemaError(f"{where}: unknown key {unknown[0]!r} (this coopgen reads format {FORMAT})")
    values = {}
    for name, f in fields.items():
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise SchemaError(f"{where}: missing key {name!r}")
            continue
        values[name] = _parse(hints[name], data[name], f"{where}.{name}")
    return cls(**values)


def read_system_info(path: Path) -> SystemInfo:
    """Parse ``path`` (a ``model.json``); a :class:`SchemaError` names the file and the key."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SchemaError(f"{path}: not a readable model.json ({exc})") from None
    version = data.get("format") if isinstance(data, dict) else None
    if version != FORMAT:
        raise SchemaError(
            f"{path}: format {version!r}, this coopgen reads format {FORMAT}: regenerate it "
            "(`make generate`, or `coopgen derive`)"
        )
    info = parse_dataclass(SystemInfo, data, str(path))
    if info.kind not in ("arm", "cooperative", "cell"):
        raise SchemaError(f"{path}.kind: expected 'arm', 'cooperative' or 'cell', got {info.kind!r}")
    return info
