"""Read and validate a serial-arm description (TOML).

The description is the only place that holds geometry and parameter values. A value may be a
number, the name of an entry in ``[quantities]``, or an arithmetic expression of such names; named
values stay symbolic in the derivation, so a parameterisation such as ``pi3 = m3*l2**2`` can be
collected from the dynamics. Every error names the file, the field and the offending value.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from .fields import (
    INERTIA_KEYS,
    FieldReader,
    Parameterization,
    check_inertia,
    read_param_sets,
    read_parameterization,
    read_quantities,
    read_toml,
    three_finite_numbers,
)


@dataclass(frozen=True)
class JointLimits:
    """A joint's limits as a URDF gives them; None where there is no limit."""

    lower: float | None = None  # rad (revolute) or m (prismatic)
    upper: float | None = None
    velocity: float | None = None  # rad/s or m/s
    effort: float | None = None  # N m or N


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
    joint_type: str = "revolute"  # or "prismatic": q_i is a displacement along the axis (m)
    limits: JointLimits | None = None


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
    # The tool frame's orientation in the tool link's frame (URDF rpy); tool_point is its origin.
    tool_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def n(self) -> int:
        return len(self.links)

    def numeric(self, expr: sp.Expr) -> float:
        return float(sp.sympify(expr).subs(self.quantities))


def load_arm(path: str | Path) -> ArmDescription:
    """Parse and validate a serial-arm description; raise :class:`DescriptionError` on any fault."""
    path = Path(path)
    data, sha256 = read_toml(path)
    return parse_arm(data, path, sha256)


def parse_arm(data: dict, path: Path, sha256: str = "") -> ArmDescription:
    symbols, values = read_quantities(data, path)
    r = FieldReader(path, symbols, values)
    name = r.get(data, "name", "name")
    if not isinstance(name, str) or not name:
        raise r.fail("name", name, "expected a non-empty string")
    gravity = r.get(data, "gravity", "gravity")
    if isinstance(gravity, bool) or not isinstance(gravity, (int, float)) or not gravity >= 0:
        raise r.fail("gravity", gravity, "expected the magnitude of g along -z, a number >= 0")

    raw_links = r.get(data, "links", "links")
    if not isinstance(raw_links, list) or not raw_links:
        raise r.fail("links", raw_links, "expected a non-empty array of tables")
    links = [read_link(r, i, raw) for i, raw in enumerate(raw_links)]
    link_names = [ln.name for ln in links]
    if len(set(link_names)) != len(link_names):
        raise r.fail("links[].name", link_names, "link names must be unique")

    tool = r.get(data, "tool", "tool")
    tool_link_name = r.get(tool, "link", "tool.link")
    if tool_link_name not in link_names:
        raise r.fail("tool.link", tool_link_name, f"no such link (links are {link_names})")
    tool_point = r.vec3(tool, "point", "tool.point")

    param = read_parameterization(r, data.get("parameters"), len(links))
    param_sets = read_param_sets(r, data.get("param_sets", {}), len(param.names))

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


def read_link(r: FieldReader, i: int, raw: Any) -> Link:
    where = f"links[{i}]"
    if not isinstance(raw, dict):
        raise r.fail(where, raw, "expected a table")
    name = r.get(raw, "name", f"{where}.name")
    joint = r.get(raw, "joint", f"{where}.joint")
    origin = r.vec3(joint, "origin", f"{where}.joint.origin")
    rpy = joint.get("rpy", [0.0, 0.0, 0.0])
    if not three_finite_numbers(rpy):
        raise r.fail(f"{where}.joint.rpy", rpy, "expected 3 finite numbers (radians)")
    axis_raw = r.get(joint, "axis", f"{where}.joint.axis")
    if not three_finite_numbers(axis_raw):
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
    check_inertia(r, f"{where}.inertia", inertia_raw, {k: r.number(v) for k, v in inertia.items()})
    return Link(
        name=str(name),
        joint_origin=origin,
        joint_rpy=tuple(float(v) for v in rpy),  # type: ignore[arg-type]
        joint_axis=tuple(float(v) for v in axis),  # type: ignore[arg-type]
        mass=mass,
        com=com,
        inertia=inertia,
    )
