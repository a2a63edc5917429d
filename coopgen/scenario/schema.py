"""The closed schema of a scenario file: every table, every key and the kind of value it takes,
for the two kinds of scenario: an arm's or a cooperative pair's in joint space (``kind = "arm"``,
the default) and a cell's in object space (``kind = "cell"``, :data:`CELL`). An unknown key, a
missing required one or a value of the wrong kind is a :class:`ScenarioError` of one line,
``FILE: field 'TABLE.KEY' = VALUE: why``. Whether a value fits the model (a gain
vector's length, a parameter-set name) is decided where the value is used: the controllers
check their own fields (``Controller.bind``), the paths theirs; their errors come back in the
same one-line form through :func:`field_error`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..control import CONTROLLERS
from ..errors import InputError

MAX_SHOWN = 60  # characters of a value shown in an error


class ScenarioError(InputError):
    """A scenario that does not follow the schema, or whose values the model refuses."""


def shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 5] + " ...]"


def fail(source: str, field: str, value: Any, why: str) -> ScenarioError:
    return ScenarioError(f"{source}: field {field!r} = {shown(value)}: {why}")


def field_error(source: str, table: str, data: dict[str, Any], exc: Exception) -> ScenarioError:
    """A library's ``ValueError`` ("kpi: K_pi must be ...") as a field error of ``table``; the
    library names the field first (its own argument name, the scenario's key). A scenario's own
    error already says where it is."""
    if isinstance(exc, ScenarioError):
        return exc
    text = str(exc)
    name, _, why = text.partition(": ")
    keys = [k.strip() for k in name.split(",")]
    known = {**ARM.tables.get(table, ARM.top), **CELL.tables.get(table, CELL.top)}
    if why and all(k in known or k in data for k in keys) and any(k in data for k in keys):
        dotted = ", ".join(f"{table}.{k}" if table else k for k in keys)
        value = next(data[k] for k in keys if k in data)
        return ScenarioError(f"{source}: field {dotted!r} = {shown(value)}: {why}")
    return ScenarioError(f"{source}: [{table}]: {text}")


# --- kinds of value ----------------------------------------------------------------------------
def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _numbers(v: Any) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(_number(x) for x in v)


KINDS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "number": (_number, "expected a finite number"),
    "positive": (lambda v: _number(v) and v > 0, "expected a positive number"),
    "nonnegative": (lambda v: _number(v) and v >= 0, "expected a number >= 0"),
    "bool": (lambda v: isinstance(v, bool), "expected true or false"),
    "string": (lambda v: isinstance(v, str) and v != "", "expected a non-empty string"),
    "numbers": (_numbers, "expected a list of finite numbers"),
    "point": (lambda v: _numbers(v) and len(v) == 3, "expected 3 finite numbers (m or rad)"),
    "rows": (
        lambda v: isinstance(v, list) and len(v) >= 2 and all(_numbers(r) for r in v),
        "expected a list of two or more lists of numbers",
    ),
    "set_or_numbers": (
        lambda v: (isinstance(v, str) and v != "") or _numbers(v),
        "expected a parameter-set name or a list of numbers",
    ),
    "number_or_numbers": (lambda v: _number(v) or _numbers(v), "expected a number or a list of numbers"),
    "gain": (
        lambda v: (isinstance(v, str) and v != "") or _number(v) or _numbers(v),
        "expected a number, a list of numbers or a parameter-set name",
    ),
}


def choice(*options: str) -> tuple[Callable[[Any], bool], str]:
    return (lambda v: v in options), f"expected one of {', '.join(repr(o) for o in options)}"


# --- the tables --------------------------------------------------------------------------------
def controller_keys(cls: type) -> dict[str, Any]:
    """A controller's table takes its dataclass fields (not ``sign``, a demonstration switch)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name == "sign":
            continue
        out[f.name] = KINDS["bool" if "bool" in str(f.type) else "gain"]
    return out


@dataclass(frozen=True)
class Layout:
    """One kind of scenario: its top-level keys, its tables (dotted names for nested ones) and
    what each requires."""

    top: dict[str, Any]
    required_top: tuple[str, ...]
    tables: dict[str, dict[str, Any]]
    required: dict[str, tuple[str, ...]]


CONTROLLER_TABLES = {name: controller_keys(cls) for name, cls in CONTROLLERS.items()}
COMMON_TOP: dict[str, Any] = {
    "kind": choice("arm", "cell"),
    "description": KINDS["string"],
    "system": KINDS["string"],
    "controller": choice(*CONTROLLERS),
    "duration": KINDS["positive"],
    "dt": KINDS["positive"],
}
ARM = Layout(
    top={
        **COMMON_TOP,
        "control_rate": KINDS["positive"],
        "saturate": KINDS["bool"],
        "error_bound": KINDS["positive"],
    },
    required_top=("system", "controller", "duration", "dt"),
    tables={
        "plant": {"parameters": KINDS["set_or_numbers"], "scale": KINDS["number_or_numbers"]},
        "path": {
            "kind": choice("line", "semicircle", "waypoints", "joint"),
            "T": KINDS["positive"],
            "p1": KINDS["point"],
            "p2": KINDS["point"],
            "up": KINDS["point"],
            "points": KINDS["rows"],
            "relative": KINDS["bool"],
            "orientation": choice("free", "hold", "turn"),
            "rotation": KINDS["point"],
            "q_start": KINDS["numbers"],
            "posture": KINDS["numbers"],
            "times": KINDS["numbers"],
            "segment": KINDS["positive"],
        },
        "path.planner": {
            k: KINDS["nonnegative"] for k in ("gain", "posture_gain", "mu_min", "damping", "tolerance")
        },
        "disturbances": {
            "friction_percent": KINDS["nonnegative"],
            "friction_speed": KINDS["positive"],
            "payload_mass": KINDS["nonnegative"],
            "torque_amplitude": KINDS["number"],
            "torque_frequency": KINDS["positive"],
        },
        **CONTROLLER_TABLES,
    },
    required={"path": ("kind",)},
)
# A cell's scenario (coopgen.scenario.cell): the object's pose path, the commanded internal
# wrench, and the plant: the cell's own model or MuJoCo.
CELL = Layout(
    top={
        **COMMON_TOP,
        "sampled": KINDS["bool"],
        "internal": KINDS["numbers"],
    },
    required_top=("kind", "system", "controller", "duration", "dt"),
    tables={
        "plant": {
            "kind": choice("own", "mujoco"),
            "parameters": KINDS["set_or_numbers"],
            "scale": KINDS["number_or_numbers"],
            "internal_gain": KINDS["nonnegative"],
        },
        "path": {
            "kind": choice("lift_turn_set_down"),
            "lift": KINDS["number"],
            "turn_deg": KINDS["number"],
            "times": KINDS["numbers"],
        },
        **CONTROLLER_TABLES,
    },
    required={"path": ("kind",)},
)


def layout_of(data: dict[str, Any]) -> Layout:
    return CELL if data.get("kind") == "cell" else ARM


def check(data: dict[str, Any], source: str) -> None:
    """Every key known, every required key present, every value of its kind."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a table of scenario fields")
    if "kind" in data:
        _check_value(source, "kind", data["kind"], COMMON_TOP["kind"])
    layout = layout_of(data)
    for key, value in data.items():
        if key in layout.tables:
            _check_table(layout, key, value, source)
        elif key not in layout.top:
            expected = ", ".join([*layout.top, *_roots(layout)])
            raise fail(source, key, value, f"unknown field; expected one of {expected}")
        else:
            _check_value(source, key, value, layout.top[key])
    for key in layout.required_top:
        if key not in data:
            raise ScenarioError(f"{source}: field {key!r} is missing (required)")
    if "path" not in data:
        raise ScenarioError(f"{source}: table [path] is missing (required)")
    if data["controller"] not in data:
        raise ScenarioError(
            f"{source}: field 'controller' = {data['controller']!r}: the scenario has no "
            f"[{data['controller']}] table of its gains"
        )


def _roots(layout: Layout) -> list[str]:
    return [t for t in layout.tables if "." not in t]


def _check_table(layout: Layout, name: str, table: Any, source: str) -> None:
    if not isinstance(table, dict):
        raise fail(source, name, table, "expected a table")
    keys = layout.tables[name]
    for key, value in table.items():
        dotted = f"{name}.{key}"
        if dotted in layout.tables:
            _check_table(layout, dotted, value, source)
            continue
        if key not in keys:
            nested = [t.split(".")[-1] for t in layout.tables if t.startswith(name + ".")]
            raise fail(source, dotted, value, f"unknown field; expected one of {', '.join([*keys, *nested])}")
        _check_value(source, dotted, value, keys[key])
    for key in layout.required.get(name, ()):
        if key not in table:
            raise ScenarioError(f"{source}: field '{name}.{key}' is missing (required)")


def _check_value(source: str, field: str, value: Any, kind: tuple[Callable[[Any], bool], str]) -> None:
    test, why = kind
    if not test(value):
        raise fail(source, field, value, why)
