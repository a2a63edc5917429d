"""Read and validate a serial-arm description (TOML).

The description is the only place that holds geometry and parameter values. A value may be a
number, the name of an entry in ``[quantities]``, or an arithmetic expression of such names; named
values stay symbolic in the derivation, so a parameterisation such as ``pi3 = m3*l2**2`` can be
collected from the dynamics. Every error names the file, the field and the offending value.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp


class DescriptionError(ValueError):
    """A description file is malformed or physically impossible."""


@dataclass(frozen=True)
class Link:
    name: str
    joint_origin: tuple[sp.Expr, sp.Expr, sp.Expr]
    joint_rpy: tuple[float, float, float]
    joint_axis: tuple[float, float, float]
    mass: sp.Expr
    com: tuple[sp.Expr, sp.Expr, sp.Expr]
    # Inertia about the centre of mass, in the link frame: xx, yy, zz, xy, xz, yz.
    inertia: dict[str, sp.Expr]


@dataclass(frozen=True)
class Parameterization:
    names: list[str]
    # None means the standard 10 parameters per link, in Pinocchio's order.
    expressions: list[sp.Expr] | None


@dataclass
class ArmDescription:
    path: Path
    name: str
    title: str
    gravity: float
    quantities: dict[sp.Symbol, sp.Rational]  # exact decimals
    links: list[Link]
    tool_link: int
    tool_point: tuple[sp.Expr, sp.Expr, sp.Expr]
    parameterization: Parameterization
    param_sets: dict[str, list[float]] = field(default_factory=dict)
    ik_branch: tuple[int, int] | None = None  # (joint index, sign) the preferred IK branch has
    sha256: str = ""

    @property
    def n(self) -> int:
        return len(self.links)

    def numeric(self, expr: sp.Expr) -> float:
        return float(sp.sympify(expr).subs(self.quantities))


INERTIA_KEYS = ("xx", "yy", "zz", "xy", "xz", "yz")


class _Reader:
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


def _rpy_is_valid(rpy: list) -> bool:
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


def load_arm(path: str | Path) -> ArmDescription:
    """Parse and validate a serial-arm description; raise :class:`DescriptionError` on any fault."""
    path = Path(path)
    data, sha256 = read_toml(path)
    return parse_arm(data, path, sha256)


def _quantities(data: dict, path: Path) -> tuple[dict[str, sp.Symbol], dict[sp.Symbol, sp.Rational]]:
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


def parse_arm(data: dict, path: Path, sha256: str = "") -> ArmDescription:
    symbols, values = _quantities(data, path)
    r = _Reader(path, symbols, values)
    name = r.get(data, "name", "name")
    if not isinstance(name, str) or not name:
        raise r.fail("name", name, "expected a non-empty string")
    gravity = r.get(data, "gravity", "gravity")
    if isinstance(gravity, bool) or not isinstance(gravity, (int, float)) or not gravity >= 0:
        raise r.fail("gravity", gravity, "expected the magnitude of g along -z, a number >= 0")

    raw_links = r.get(data, "links", "links")
    if not isinstance(raw_links, list) or not raw_links:
        raise r.fail("links", raw_links, "expected a non-empty array of tables")
    links = [_link(r, i, raw) for i, raw in enumerate(raw_links)]
    link_names = [ln.name for ln in links]
    if len(set(link_names)) != len(link_names):
        raise r.fail("links[].name", link_names, "link names must be unique")

    tool = r.get(data, "tool", "tool")
    tool_link_name = r.get(tool, "link", "tool.link")
    if tool_link_name not in link_names:
        raise r.fail("tool.link", tool_link_name, f"no such link (links are {link_names})")
    tool_point = r.vec3(tool, "point", "tool.point")

    param = _parameterization(r, data.get("parameters"), len(links))
    param_sets = _param_sets(r, data.get("param_sets", {}), len(param.names))

    ik_branch = None
    if "ik" in data:
        ik = data["ik"]
        joint = r.get(ik, "branch_joint", "ik.branch_joint")
        if joint not in link_names:
            raise r.fail("ik.branch_joint", joint, f"no such link (links are {link_names})")
        sign = r.get(ik, "branch_sign", "ik.branch_sign")
        if sign not in (-1, 1):
            raise r.fail("ik.branch_sign", sign, "expected -1 or 1")
        ik_branch = (link_names.index(joint), int(sign))

    return ArmDescription(
        path=path,
        name=name,
        title=str(data.get("title", name)),
        gravity=float(gravity),
        quantities=values,
        links=links,
        tool_link=link_names.index(tool_link_name),
        tool_point=tool_point,
        parameterization=param,
        param_sets=param_sets,
        ik_branch=ik_branch,
        sha256=sha256,
    )


def _link(r: _Reader, i: int, raw: Any) -> Link:
    where = f"links[{i}]"
    if not isinstance(raw, dict):
        raise r.fail(where, raw, "expected a table")
    name = r.get(raw, "name", f"{where}.name")
    joint = r.get(raw, "joint", f"{where}.joint")
    origin = r.vec3(joint, "origin", f"{where}.joint.origin")
    rpy = joint.get("rpy", [0.0, 0.0, 0.0])
    if not _rpy_is_valid(rpy):
        raise r.fail(f"{where}.joint.rpy", rpy, "expected 3 finite numbers (radians)")
    axis_raw = r.get(joint, "axis", f"{where}.joint.axis")
    if not _rpy_is_valid(axis_raw):
        raise r.fail(f"{where}.joint.axis", axis_raw, "expected 3 finite numbers")
    axis = np.asarray(axis_raw, dtype=float)
    if np.linalg.norm(axis) < 1e-12:
        raise r.fail(f"{where}.joint.axis", axis_raw, "the joint axis must not be zero")
    if abs(np.linalg.norm(axis) - 1.0) > 1e-9:
        raise r.fail(f"{where}.joint.axis", axis_raw, "the joint axis must be a unit vector")

    mass = r.expr(r.get(raw, "mass", f"{where}.mass"), f"{where}.mass")
    if r.number(mass) < 0:
        raise r.fail(f"{where}.mass", raw["mass"], f"mass must be >= 0 (evaluates to {r.number(mass)})")
    com = r.vec3(raw, "com", f"{where}.com")
    inertia_raw = r.get(raw, "inertia", f"{where}.inertia")
    if not isinstance(inertia_raw, dict):
        raise r.fail(f"{where}.inertia", inertia_raw, "expected a table with xx, yy, zz[, xy, xz, yz]")
    extra = sorted(set(inertia_raw) - set(INERTIA_KEYS))
    if extra:
        raise r.fail(f"{where}.inertia.{extra[0]}", inertia_raw[extra[0]], "unknown inertia entry")
    inertia = {}
    for key in INERTIA_KEYS:
        if key in ("xx", "yy", "zz"):
            value = r.get(inertia_raw, key, f"{where}.inertia.{key}")
        else:
            value = inertia_raw.get(key, 0)
        inertia[key] = r.expr(value, f"{where}.inertia.{key}")
    _check_inertia(r, f"{where}.inertia", inertia_raw, {k: r.number(v) for k, v in inertia.items()})
    return Link(
        name=str(name),
        joint_origin=origin,
        joint_rpy=tuple(float(v) for v in rpy),  # type: ignore[arg-type]
        joint_axis=tuple(float(v) for v in axis),  # type: ignore[arg-type]
        mass=mass,
        com=com,
        inertia=inertia,
    )


def _check_inertia(r: _Reader, where: str, raw: dict, v: dict[str, float]) -> None:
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


def _parameterization(r: _Reader, raw: Any, n_links: int) -> Parameterization:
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


def _param_sets(r: _Reader, raw: Any, n_params: int) -> dict[str, list[float]]:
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
