"""The closed schema of a scenario file: every table, every key and the kind of value it takes.
An unknown key, a missing required one or a value of the wrong kind is a :class:`ScenarioError`
of one line, ``FILE: field 'TABLE.KEY' = VALUE: why``. Whether a value fits the model (a gain
vector's length, a parameter-set name) is decided where the value is used: the controllers
check their own fields (``Controller.bind``), the paths theirs; their errors come back in the
same one-line form through :func:`field_error`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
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
    known = TABLES.get(table, TOP)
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
def _controller_keys(cls: type) -> dict[str, Any]:
    """A controller's table takes its dataclass fields (not ``sign``, a demonstration switch)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name == "sign":
            continue
        out[f.name] = KINDS["bool" if "bool" in str(f.type) else "gain"]
    return out


TOP: dict[str, Any] = {
    "description": KINDS["string"],
    "system": KINDS["string"],
    "controller": choice(*CONTROLLERS),
    "duration": KINDS["positive"],
    "dt": KINDS["positive"],
    "control_rate": KINDS["positive"],
    "saturate": KINDS["bool"],
    "error_bound": KINDS["positive"],
}
REQUIRED_TOP = ("system", "controller", "duration", "dt")
TABLES: dict[str, dict[str, Any]] = {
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
    **{name: _controller_keys(cls) for name, cls in CONTROLLERS.items()},
}
REQUIRED = {"path": ("kind",)}


def check(data: dict[str, Any], source: str) -> None:
    """Every key known, every required key present, every value of its kind."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: expected a table of scenario fields")
    for key, value in data.items():
        if key in TABLES:
            _check_table(data, key, value, source)
        elif key not in TOP:
            raise fail(source, key, value, f"unknown field; expected one of {', '.join([*TOP, *_roots()])}")
        else:
            _check_value(source, key, value, TOP[key])
    for key in REQUIRED_TOP:
        if key not in data:
            raise ScenarioError(f"{source}: field {key!r} is missing (required)")
    if "path" not in data:
        raise ScenarioError(f"{source}: table [path] is missing (required)")
    if data["controller"] not in data:
        raise ScenarioError(
            f"{source}: field 'controller' = {data['controller']!r}: the scenario has no "
            f"[{data['controller']}] table of its gains"
        )


def _roots() -> list[str]:
    return [t for t in TABLES if "." not in t]


def _check_table(data: dict[str, Any], name: str, table: Any, source: str) -> None:
    if not isinstance(table, dict):
        raise fail(source, name, table, "expected a table")
    keys = TABLES[name]
    for key, value in table.items():
        dotted = f"{name}.{key}"
        if dotted in TABLES:
            _check_table(data, dotted, value, source)
            continue
        if key not in keys:
            nested = [t.split(".")[-1] for t in TABLES if t.startswith(name + ".")]
            raise fail(source, dotted, value, f"unknown field; expected one of {', '.join([*keys, *nested])}")
        _check_value(source, dotted, value, keys[key])
    for key in REQUIRED.get(name, ()):
        if key not in table:
            raise ScenarioError(f"{source}: field '{name}.{key}' is missing (required)")


def _check_value(source: str, field: str, value: Any, kind: tuple[Callable[[Any], bool], str]) -> None:
    test, why = kind
    if not test(value):
        raise fail(source, field, value, why)
