"""Reading description files: the error type, field access that names the file, the field and the
value, and the parts every kind of description shares (quantities, parameters, parameter sets,
inertia checks).
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp


class DescriptionError(ValueError):
    """A description file is malformed or physically impossible."""


@dataclass(frozen=True)
class Parameterization:
    names: list[str]
    # None means the standard 10 parameters per link, in Pinocchio's order.
    expressions: list[sp.Expr] | None


INERTIA_KEYS = ("xx", "yy", "zz", "xy", "xz", "yz")


class FieldReader:
    """Field access that reports the file, the dotted field name and the value on failure."""

    def __init__(self, path: Path, quantities: dict[str, sp.Symbol], values: dict[sp.Symbol, sp.Rational]):
        self.path = path
        self.symbols = quantities
        self.values = values

    def fail(self, where: str, value: Any, why: str) -> DescriptionError:
        return DescriptionError(f"{self.path}: field '{where}' = {value!r}: {why}")

    def get(self, table: dict, key: str, where: str) -> Any:
        if not isinstance(table, dict) or key not in table:
            raise DescriptionError(f"{self.path}: field '{where}' is missing")
        return table[key]

    def expr(self, value: Any, where: str) -> sp.Expr:
        if isinstance(value, bool):
            raise self.fail(where, value, "expected a number or a quantity name")
        if isinstance(value, (int, float)):
            if not math.isfinite(value):
                raise self.fail(where, value, "must be finite")
            # Exact decimals keep symbolic identities exact (e.g. X = 2H + m_o J^T J).
            return sp.Integer(value) if isinstance(value, int) else sp.Rational(repr(value))
        if isinstance(value, str):
            try:
                e = sp.parse_expr(value, local_dict=dict(self.symbols), evaluate=True)
            except Exception as exc:  # sympy raises many types for bad syntax
                raise self.fail(where, value, f"not an expression ({exc.__class__.__name__})") from None
            unknown = sorted(str(s) for s in e.free_symbols if s not in self.values)
            if unknown:
                raise self.fail(where, value, f"unknown quantity {', '.join(unknown)}")
            return e
        raise self.fail(where, value, "expected a number or a quantity name")

    def number(self, e: sp.Expr) -> float:
        return float(e.subs(self.values))

    def vec3(self, table: dict, key: str, where: str) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        value = self.get(table, key, where)
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(where, value, "expected a list of 3 values")
        return tuple(self.expr(v, f"{where}[{i}]") for i, v in enumerate(value))  # type: ignore[return-value]


def three_finite_numbers(rpy: list) -> bool:
    return (
        isinstance(rpy, list)
        and len(rpy) == 3
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in rpy)
    )


def read_toml(path: Path) -> tuple[dict, str]:
    """A description file's table and the sha256 of its bytes (named in generated headers)."""
    raw = path.read_bytes()
    try:
        data = tomllib.loads(raw.decode())
    except tomllib.TOMLDecodeError as exc:
        raise DescriptionError(f"{path}: not valid TOML: {exc}") from None
    return data, hashlib.sha256(raw).hexdigest()


def read_quantities(data: dict, path: Path) -> tuple[dict[str, sp.Symbol], dict[sp.Symbol, sp.Rational]]:
    table = data.get("quantities", {})
    if not isinstance(table, dict):
        raise DescriptionError(f"{path}: field 'quantities' = {table!r}: expected a table")
    names: dict[str, sp.Symbol] = {}
    values: dict[sp.Symbol, sp.Rational] = {}
    for key, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise DescriptionError(f"{path}: field 'quantities.{key}' = {value!r}: expected a finite number")
        sym = sp.Symbol(key, real=True)
        names[key] = sym
        values[sym] = sp.Integer(value) if isinstance(value, int) else sp.Rational(repr(value))
    return names, values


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
    names = r.get(raw, "names", "parameters.names")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise r.fail("parameters.names", names, "expected a non-empty list of names")
    if len(set(names)) != len(names):
        raise r.fail("parameters.names", names, "names must be unique")
    exprs_raw = r.get(raw, "expressions", "parameters.expressions")
    missing = [n for n in names if n not in exprs_raw]
    if missing:
        raise DescriptionError(f"{r.path}: field 'parameters.expressions.{missing[0]}' is missing")
    extra = sorted(set(exprs_raw) - set(names))
    if extra:
        raise r.fail(f"parameters.expressions.{extra[0]}", exprs_raw[extra[0]], "not in parameters.names")
    exprs = [r.expr(exprs_raw[n], f"parameters.expressions.{n}") for n in names]
    return Parameterization(names=names, expressions=exprs)


def read_param_sets(r: FieldReader, raw: Any, n_params: int) -> dict[str, list[float]]:
    if not isinstance(raw, dict):
        raise r.fail("param_sets", raw, "expected a table of named vectors")
    sets: dict[str, list[float]] = {}
    for key, vec in raw.items():
        where = f"param_sets.{key}"
        if key == "nominal":
            raise r.fail(where, vec, "'nominal' is computed from the description and cannot be given")
        if not isinstance(vec, list) or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in vec
        ):
            raise r.fail(where, vec, "expected a list of finite numbers")
        if len(vec) != n_params:
            raise r.fail(where, vec, f"has {len(vec)} entries, the parameter vector has {n_params}")
        sets[key] = [float(x) for x in vec]
    return sets
