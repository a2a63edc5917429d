"""Reading description fields: the error type, field access that names the file, the field and the
value, and the parts every kind of description shares (quantities, inertia, parameters, parameter
sets).

Every error is one line, ``FILE: field 'X' = VALUE: why`` (or ``FILE: field 'X' is missing``);
a value too long to show is cut.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from .expressions import ExpressionError, UnknownQuantity, parse_expression
from .names import name_problem, quantity_problem
from .schema import (
    INERTIA_KEYS,
    MAX_ANGLE,
    MAX_INERTIA,
    MAX_LENGTH,
    MAX_MASS,
    MAX_PARAM_SETS,
    MAX_PARAMETER_VALUE,
    MAX_PARAMETERS,
    MAX_QUANTITIES,
    MAX_QUANTITY,
    MAX_TITLE,
    PARAMETER_KEYS,
    unknown_key,
)

__all__ = ["INERTIA_KEYS", "DescriptionError", "FieldReader", "Parameterization"]

MAX_SHOWN = 120  # characters of a value shown in a message


class DescriptionError(ValueError):
    """A description file is malformed or physically impossible."""


@dataclass(frozen=True)
class Parameterization:
    names: list[str]
    # None means the standard 10 parameters per link, in Pinocchio's order.
    expressions: list[sp.Expr] | None


def shown(value: Any) -> str:
    """repr of a value, cut to MAX_SHOWN characters (repr keeps a newline in a value escaped)."""
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


def field_name(where: str) -> str:
    """A dotted field name as shown: a key holding a newline or other control character is
    escaped, so the message stays one line; an overlong key is cut."""
    if not where.isprintable():
        where = where.encode("unicode_escape").decode("ascii")
    return where if len(where) <= MAX_SHOWN else where[: MAX_SHOWN - 3] + "..."


def is_number(value: Any) -> bool:
    """A TOML integer or float (not a boolean), finite (an integer too large for a float is not)."""
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return abs(value) <= sys.float_info.max
    return isinstance(value, float) and math.isfinite(value)


def exact_number(value: int | float) -> sp.Expr:
    # Exact decimals keep symbolic identities exact (e.g. X = 2H + m_o J^T J).
    return sp.Integer(value) if isinstance(value, int) else sp.Rational(repr(value))


_MISSING = object()


class FieldReader:
    """Field access that reports the file, the dotted field name and the value on failure."""

    def __init__(self, path: Path, quantities: dict[str, sp.Symbol], values: dict[sp.Symbol, sp.Rational]):
        self.path = path
        self.symbols = quantities
        self.values = values

    def fail(self, where: str, value: Any, why: str) -> DescriptionError:
        return DescriptionError(f"{self.path}: field '{field_name(where)}' = {shown(value)}: {why}")

    def get(self, table: dict, key: str, where: str, default: Any = _MISSING) -> Any:
        if isinstance(table, dict) and key in table:
            return table[key]
        if default is _MISSING:
            raise DescriptionError(f"{self.path}: field '{field_name(where)}' is missing")
        return default

    def keys(self, table: dict, where: str, allowed: tuple[str, ...]) -> None:
        """The schema is closed: a key outside ``allowed`` is an error naming the nearest one."""
        bad = unknown_key(table, allowed)
        if bad is not None:
            key, why = bad
            raise self.fail(f"{where}.{key}" if where else key, table[key], why)

    def table(
        self, parent: dict, key: str, where: str, allowed: tuple[str, ...] | None, default: Any = _MISSING
    ) -> dict:
        """A sub-table with only ``allowed`` keys (any keys when None)."""
        value = self.get(parent, key, where, default)
        if not isinstance(value, dict):
            raise self.fail(where, value, "expected a table")
        if allowed is not None:
            self.keys(value, where, allowed)
        return value

    def tables(self, parent: dict, key: str, where: str, most: int) -> list[dict]:
        """A non-empty array of tables, at most ``most`` long."""
        value = self.get(parent, key, where)
        if not isinstance(value, list) or not value:
            raise self.fail(where, value, "expected a non-empty array of tables")
        if len(value) > most:
            raise self.fail(where, f"{len(value)} entries", f"at most {most} are allowed")
        for i, entry in enumerate(value):
            if not isinstance(entry, dict):
                raise self.fail(f"{where}[{i}]", entry, "expected a table")
        return value

    def name(self, table: dict, key: str, where: str, system: bool = False) -> str:
        value = self.get(table, key, where)
        why = name_problem(value, system)
        if why is not None:
            raise self.fail(where, value, why)
        return value

    def title(self, data: dict, default: str) -> str:
        value = data.get("title", default)
        if not isinstance(value, str) or len(value) > MAX_TITLE or not value.isprintable():
            raise self.fail(
                "title", value, f"expected one line of printable text, at most {MAX_TITLE} characters"
            )
        return value

    def real(
        self, table: dict, key: str, where: str, lo: float, hi: float, why: str, default: Any = _MISSING
    ) -> float:
        """A plain number (no expression) with lo <= value <= hi."""
        value = self.get(table, key, where, default)
        if not is_number(value) or not lo <= value <= hi:
            raise self.fail(where, value, why)
        return float(value)

    def expr(self, value: Any, where: str) -> sp.Expr:
        """A number, or an expression of the quantities by the grammar of expressions.py."""
        if isinstance(value, bool):
            raise self.fail(where, value, "expected a number or a quantity name")
        if isinstance(value, (int, float)):
            if not is_number(value):
                raise self.fail(where, value, "must be finite")
            if abs(value) > MAX_PARAMETER_VALUE:
                raise self.fail(where, value, f"beyond +-{MAX_PARAMETER_VALUE:g}")
            return exact_number(value)
        if isinstance(value, str):
            try:
                return parse_expression(value, self.values)
            except UnknownQuantity as exc:
                raise self.fail(where, value, str(exc)) from None
            except ExpressionError as exc:
                raise self.fail(where, value, f"not an expression: {exc}") from None
        raise self.fail(where, value, "expected a number or a quantity name")

    def number(self, e: sp.Expr) -> float:
        return float(e.subs(self.values))

    def bounded(self, value: Any, where: str, bound: float, unit: str) -> sp.Expr:
        """An expression whose value lies in [-bound, bound]."""
        e = self.expr(value, where)
        x = self.number(e)
        if not abs(x) <= bound:
            raise self.fail(
                where, value, f"out of range: expected |value| <= {bound:g} {unit} (evaluates to {x:g})"
            )
        return e

    def mass(self, table: dict, where: str, positive: bool) -> sp.Expr:
        """``mass`` in kg: >= 0 (> 0 when ``positive``) and at most MAX_MASS."""
        value = self.get(table, "mass", where)
        e = self.expr(value, where)
        m = self.number(e)
        if (positive and not m > 0) or m < 0:
            raise self.fail(where, value, f"mass must be {'>' if positive else '>='} 0 (evaluates to {m})")
        if m > MAX_MASS:
            raise self.fail(
                where, value, f"out of range: expected mass <= {MAX_MASS:g} kg (evaluates to {m:g})"
            )
        return e

    def vec3(self, table: dict, key: str, where: str) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        """Three coordinates in metres, each within +-MAX_LENGTH."""
        value = self.get(table, key, where)
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(where, value, "expected a list of 3 values")
        return tuple(self.bounded(v, f"{where}[{i}]", MAX_LENGTH, "m") for i, v in enumerate(value))  # type: ignore[return-value]

    def angles(self, table: dict, key: str, where: str) -> tuple[float, float, float]:
        """Roll, pitch, yaw (rad) as plain numbers; [0, 0, 0] when absent."""
        value = self.get(table, key, where, [0.0, 0.0, 0.0])
        if not three_finite_numbers(value):
            raise self.fail(where, value, "expected 3 finite numbers (radians)")
        if any(abs(v) > MAX_ANGLE for v in value):
            raise self.fail(
                where, value, f"out of range: expected |angle| <= {MAX_ANGLE:.4f} rad (two turns)"
            )
        return tuple(float(v) for v in value)  # type: ignore[return-value]


def three_finite_numbers(rpy: Any) -> bool:
    return isinstance(rpy, list) and len(rpy) == 3 and all(is_number(v) for v in rpy)


def quantity_entries(path: Path, table: Any) -> list[tuple[str, sp.Rational]]:
    """The ``[quantities]`` table: named finite numbers within +-MAX_QUANTITY."""
    r = FieldReader(path, {}, {})
    if not isinstance(table, dict):
        raise r.fail("quantities", table, "expected a table")
    if len(table) > MAX_QUANTITIES:
        raise r.fail("quantities", f"{len(table)} entries", f"at most {MAX_QUANTITIES} are allowed")
    out = []
    for key, value in table.items():
        why = quantity_problem(key)
        if why is not None:
            raise r.fail(f"quantities.{key}", value, why)
        if not is_number(value):
            raise r.fail(f"quantities.{key}", value, "expected a finite number")
        if abs(value) > MAX_QUANTITY:
            raise r.fail(f"quantities.{key}", value, f"out of range: expected |value| <= {MAX_QUANTITY:g}")
        out.append((key, exact_number(value)))
    return out


def read_quantities(data: dict, path: Path) -> tuple[dict[str, sp.Symbol], dict[sp.Symbol, sp.Rational]]:
    names: dict[str, sp.Symbol] = {}
    values: dict[sp.Symbol, sp.Rational] = {}
    for key, value in quantity_entries(path, data.get("quantities", {})):
        sym = sp.Symbol(key, real=True)
        names[key] = sym
        values[sym] = value
    return names, values


def read_inertia(r: FieldReader, owner: dict, where: str) -> dict[str, sp.Expr]:
    """xx, yy, zz (required), xy, xz, yz (0 when absent) about the CoM: bounded and physical."""
    raw = r.get(owner, "inertia", where)
    if not isinstance(raw, dict):
        raise r.fail(where, raw, "expected a table with xx, yy, zz[, xy, xz, yz]")
    r.keys(raw, where, INERTIA_KEYS)
    inertia = {}
    for key in INERTIA_KEYS:
        value = r.get(raw, key, f"{where}.{key}", 0 if key in ("xy", "xz", "yz") else _MISSING)
        inertia[key] = r.bounded(value, f"{where}.{key}", MAX_INERTIA, "kg m^2")
    check_inertia(r, where, raw, {k: r.number(v) for k, v in inertia.items()})
    return inertia


def check_inertia(r: FieldReader, where: str, raw: dict, v: dict[str, float]) -> None:
    tensor = np.array([[v["xx"], v["xy"], v["xz"]], [v["xy"], v["yy"], v["yz"]], [v["xz"], v["yz"], v["zz"]]])
    eig = np.linalg.eigvalsh(tensor)
    tol = 1e-12 * max(1.0, float(np.abs(tensor).max()))
    if eig[0] < -tol:
        raise r.fail(where, raw, f"inertia tensor is not positive semi-definite (eigenvalues {eig.tolist()})")
    # Principal moments of a real body satisfy the triangle inequality.
    a, b, c = (float(x) for x in sorted(eig))  # plain floats read better in the message
    if a + b < c - tol:
        raise r.fail(
            where, raw, f"principal moments {[a, b, c]} break the triangle inequality ({a} + {b} < {c})"
        )


def read_parameterization(r: FieldReader, raw: Any, n_links: int) -> Parameterization:
    if raw is None:
        names = [
            f"{p}_{i + 1}"
            for i in range(n_links)
            for p in ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
        ]
        return Parameterization(names=names, expressions=None)
    if not isinstance(raw, dict):
        raise r.fail("parameters", raw, "expected a table with names and expressions")
    r.keys(raw, "parameters", PARAMETER_KEYS)
    names = r.get(raw, "names", "parameters.names")
    if not isinstance(names, list) or not names:
        raise r.fail("parameters.names", names, "expected a non-empty list of names")
    if len(names) > MAX_PARAMETERS:
        raise r.fail("parameters.names", f"{len(names)} names", f"at most {MAX_PARAMETERS} are allowed")
    for i, name in enumerate(names):
        why = name_problem(name)
        if why is not None:
            raise r.fail(f"parameters.names[{i}]", name, why)
    if len(set(names)) != len(names):
        raise r.fail("parameters.names", names, "names must be unique")
    # A key that is not a parameter name is reported (with the nearest name) before a missing one.
    exprs_raw = r.table(raw, "expressions", "parameters.expressions", tuple(names))
    missing = [n for n in names if n not in exprs_raw]
    if missing:
        raise DescriptionError(f"{r.path}: field 'parameters.expressions.{missing[0]}' is missing")
    exprs = [r.expr(exprs_raw[n], f"parameters.expressions.{n}") for n in names]
    return Parameterization(names=names, expressions=exprs)


def read_param_sets(r: FieldReader, raw: Any, n_params: int) -> dict[str, list[float]]:
    if not isinstance(raw, dict):
        raise r.fail("param_sets", raw, "expected a table of named vectors")
    if len(raw) > MAX_PARAM_SETS:
        raise r.fail("param_sets", f"{len(raw)} sets", f"at most {MAX_PARAM_SETS} are allowed")
    sets: dict[str, list[float]] = {}
    for key, vec in raw.items():
        where = f"param_sets.{key}"
        why = name_problem(key)
        if why is not None:
            raise r.fail(where, vec, why)
        if key == "nominal":
            raise r.fail(where, vec, "'nominal' is computed from the description and cannot be given")
        if not isinstance(vec, list) or not all(is_number(x) for x in vec):
            raise r.fail(where, vec, "expected a list of finite numbers")
        if len(vec) != n_params:
            raise r.fail(where, vec, f"has {len(vec)} entries, the parameter vector has {n_params}")
        if any(abs(x) > MAX_PARAMETER_VALUE for x in vec):
            raise r.fail(where, vec, f"out of range: expected |entry| <= {MAX_PARAMETER_VALUE:g}")
        sets[key] = [float(x) for x in vec]
    return sets


def grasp_entries(
    r: FieldReader, data: dict, names: list[str], keys: tuple[str, ...], kinds: Any, most: int
) -> Iterator[tuple[str, dict, int, str]]:
    """Each ``[[grasps]]`` entry as (its field path, the entry, its arm's index, its type); an
    unknown arm, an arm's second grasp and an unknown type are refused, and so, at the end, is an
    arm that holds nothing."""
    raw = r.tables(data, "grasps", "grasps", most)
    taken: set[int] = set()
    for i, entry in enumerate(raw):
        where = f"grasps[{i}]"
        r.keys(entry, where, keys)
        arm = r.get(entry, "arm", f"{where}.arm")
        if arm not in names:
            raise r.fail(f"{where}.arm", arm, f"no such arm (arms are {names})")
        k = names.index(arm)
        if k in taken:
            raise r.fail(f"{where}.arm", arm, "this arm already has a grasp")
        kind = r.get(entry, "type", f"{where}.type")
        if not isinstance(kind, str) or kind not in kinds:
            raise r.fail(f"{where}.type", kind, f"expected one of {sorted(kinds)}")
        taken.add(k)
        yield where, entry, k, kind
    free = [name for k, name in enumerate(names) if k not in taken]
    if free:
        raise r.fail(
            "grasps", [g.get("arm") for g in raw], f"arm {free[0]!r} holds nothing: every arm needs a grasp"
        )
