"""Read and validate a serial-arm description (TOML).

The description is the only place that holds geometry and parameter values. A value may be a
number, the name of an entry in ``[quantities]``, or an arithmetic expression of such names (by the
grammar of expressions.py, never evaluated); named values stay symbolic in the derivation, so a
parameterisation such as ``pi3 = m3*l2**2`` can be collected from the dynamics. The keys of every
table are closed and the numbers bounded (schema.py), names are identifiers (names.py). Every error
is one line naming the file, the field and the offending value.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp

from .fields import (
    FieldReader,
    Parameterization,
    read_inertia,
    read_param_sets,
    read_parameterization,
    read_quantities,
    three_finite_numbers,
)
from .files import read_toml
from .schema import (
    ARM_KEYS,
    IK_KEYS,
    JOINT_KEYS,
    JOINT_LIMIT_KEYS,
    JOINT_TYPES,
    LINK_KEYS,
    MAX_GRAVITY,
    MAX_JOINT_EFFORT,
    MAX_JOINT_POSITION,
    MAX_JOINT_VELOCITY,
    MAX_LINKS,
    TOOL_KEYS,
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
    joint_name: str | None = None  # the joint's own name (a URDF's), where it has one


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
        if isinstance(expr, sp.Basic):
            return float(expr.subs(self.quantities))
        return float(expr)


def load_arm(path: str | Path) -> ArmDescription:
    """Parse and validate a serial-arm description; raise :class:`DescriptionError` on any fault."""
    path = Path(path)
    data, sha256 = read_toml(path)
    return parse_arm(data, path, sha256)


def parse_arm(data: dict, path: Path, sha256: str = "") -> ArmDescription:
    r0 = FieldReader(path, {}, {})
    r0.keys(data, "", ARM_KEYS)
    kind = data.get("kind", "arm")
    if kind != "arm":
        raise r0.fail("kind", kind, "expected 'arm' (a serial-arm description)")
    symbols, values = read_quantities(data, path)
    r = FieldReader(path, symbols, values)
    name = r.name(data, "name", "name", system=True)
    title = r.title(data, name)
    gravity = r.real(
        data,
        "gravity",
        "gravity",
        0.0,
        MAX_GRAVITY,
        f"expected the magnitude of g along -z, a number >= 0 and <= {MAX_GRAVITY:g} (m/s^2)",
    )

    raw_links = r.tables(data, "links", "links", MAX_LINKS)
    links = [read_link(r, i, raw) for i, raw in enumerate(raw_links)]
    link_names = [ln.name for ln in links]
    if len(set(link_names)) != len(link_names):
        raise r.fail("links[].name", link_names, "link names must be unique")
    check_moving_mass(r, links)

    tool = r.table(data, "tool", "tool", TOOL_KEYS)
    tool_link_name = r.get(tool, "link", "tool.link")
    if tool_link_name not in link_names:
        raise r.fail("tool.link", tool_link_name, f"no such link (links are {link_names})")
    tool_point = r.vec3(tool, "point", "tool.point")
    tool_rpy = r.angles(tool, "rpy", "tool.rpy")

    param = read_parameterization(r, data.get("parameters"), len(links))
    param_sets = read_param_sets(r, data.get("param_sets", {}), len(param.names))

    ik_branch = None
    if "ik" in data:
        ik = r.table(data, "ik", "ik", IK_KEYS)
        joint = r.get(ik, "branch_joint", "ik.branch_joint")
        if joint not in link_names:
            raise r.fail("ik.branch_joint", joint, f"no such link (links are {link_names})")
        sign = r.get(ik, "branch_sign", "ik.branch_sign")
        if isinstance(sign, bool) or sign not in (-1, 1):
            raise r.fail("ik.branch_sign", sign, "expected -1 or 1")
        ik_branch = (link_names.index(joint), int(sign))

    return ArmDescription(
        path=path,
        name=name,
        title=title,
        gravity=gravity,
        quantities=values,
        links=links,
        tool_link=link_names.index(tool_link_name),
        tool_point=tool_point,
        parameterization=param,
        param_sets=param_sets,
        ik_branch=ik_branch,
        sha256=sha256,
        tool_rpy=tool_rpy,
    )


def read_link(r: FieldReader, i: int, raw: dict) -> Link:
    where = f"links[{i}]"
    r.keys(raw, where, LINK_KEYS)
    name = r.name(raw, "name", f"{where}.name")
    joint = r.table(raw, "joint", f"{where}.joint", JOINT_KEYS)
    origin = r.vec3(joint, "origin", f"{where}.joint.origin")
    rpy = r.angles(joint, "rpy", f"{where}.joint.rpy")
    axis_raw = r.get(joint, "axis", f"{where}.joint.axis")
    if not three_finite_numbers(axis_raw):
        raise r.fail(f"{where}.joint.axis", axis_raw, "expected 3 finite numbers")
    if any(abs(v) > 1 + 1e-9 for v in axis_raw):  # also keeps the norm below from overflowing
        raise r.fail(f"{where}.joint.axis", axis_raw, "the joint axis must be a unit vector")
    axis = np.asarray(axis_raw, dtype=float)
    if np.linalg.norm(axis) < 1e-12:
        raise r.fail(f"{where}.joint.axis", axis_raw, "the joint axis must not be zero")
    if abs(np.linalg.norm(axis) - 1.0) > 1e-9:
        raise r.fail(f"{where}.joint.axis", axis_raw, "the joint axis must be a unit vector")
    joint_type = r.get(joint, "type", f"{where}.joint.type", "revolute")
    if not isinstance(joint_type, str) or joint_type not in JOINT_TYPES:
        raise r.fail(f"{where}.joint.type", joint_type, f"expected one of {list(JOINT_TYPES)}")
    limits = read_limits(r, joint, f"{where}.joint.limits") if "limits" in joint else None
    joint_name = r.name(joint, "name", f"{where}.joint.name") if "name" in joint else None

    mass = r.mass(raw, f"{where}.mass", positive=False)
    com = r.vec3(raw, "com", f"{where}.com")
    inertia = read_inertia(r, raw, f"{where}.inertia")
    return Link(
        name=name,
        joint_origin=origin,
        joint_rpy=rpy,
        joint_axis=tuple(float(v) for v in axis),  # type: ignore[arg-type]
        mass=mass,
        com=com,
        inertia=inertia,
        joint_type=joint_type,
        limits=limits,
        joint_name=joint_name,
    )


def read_limits(r: FieldReader, joint: dict, where: str) -> JointLimits:
    """``limits = { lower, upper, velocity, effort }``, any subset (as a URDF gives them)."""
    raw = r.table(joint, "limits", where, JOINT_LIMIT_KEYS)
    position = f"expected a finite number, |value| <= {MAX_JOINT_POSITION:g} (rad or m)"
    lower = upper = velocity = effort = None
    if "lower" in raw:
        lower = r.real(raw, "lower", f"{where}.lower", -MAX_JOINT_POSITION, MAX_JOINT_POSITION, position)
    if "upper" in raw:
        upper = r.real(raw, "upper", f"{where}.upper", -MAX_JOINT_POSITION, MAX_JOINT_POSITION, position)
    if lower is not None and upper is not None and lower > upper:
        raise r.fail(where, raw, f"lower {lower:g} is above upper {upper:g}")
    if "velocity" in raw:
        velocity = r.real(
            raw,
            "velocity",
            f"{where}.velocity",
            0.0,
            MAX_JOINT_VELOCITY,
            f"expected 0 < velocity <= {MAX_JOINT_VELOCITY:g} (rad/s or m/s)",
        )
        if velocity == 0:
            raise r.fail(
                f"{where}.velocity", raw["velocity"], "expected 0 < velocity (a limit of 0 stops the joint)"
            )
    if "effort" in raw:
        effort = r.real(
            raw,
            "effort",
            f"{where}.effort",
            0.0,
            MAX_JOINT_EFFORT,
            f"expected 0 < effort <= {MAX_JOINT_EFFORT:g} (N m or N)",
        )
        if effort == 0:
            raise r.fail(
                f"{where}.effort", raw["effort"], "expected 0 < effort (a limit of 0 stops the joint)"
            )
    return JointLimits(lower=lower, upper=upper, velocity=velocity, effort=effort)


def check_moving_mass(r: FieldReader, links: list[Link]) -> None:
    """Some link has mass, and every joint moves some mass or inertia: otherwise H has a zero row
    (all masses zero gives H = 0, or a zero-gravity model with no weight at all)."""
    masses = [r.number(link.mass) for link in links]
    if not any(m > 0 for m in masses):
        raise r.fail(
            "links[].mass", masses, "every link has zero mass: at least one moving body must have mass > 0"
        )
    carried = 0.0
    for i in reversed(range(len(links))):
        carried += masses[i] + sum(r.number(links[i].inertia[k]) for k in ("xx", "yy", "zz"))
        if carried <= 0:
            raise r.fail(
                f"links[{i}].mass",
                masses[i],
                f"joint {links[i].name!r} moves no mass and no inertia: H would be singular",
            )
