"""Read and validate a cooperative system description (TOML): arms, one carried object, grasps.

A cooperative file reuses serial-arm description files (``description = "paper-arm.toml"``, relative
to the cooperative file) and places each arm's base in a common world frame. The object has a mass,
a centre of mass and an inertia tensor about it in the object's own frame, and a nominal pose; each
arm holds it through one grasp, ``rigid`` (no relative motion of the arm's last link and the
object) or ``point`` (a spherical contact at the arm's tool point), at a point given in the object's
frame. ``object.motion = "translation"`` states that the object only translates (the paper's
reading of "no relative motion" for two 3-DoF arms; paper-notes).

This module checks what the file alone decides: the fields, and the count of degrees of freedom of
the closed chain. Whether the contacts can be reached and whether the nominal pose is singular is
decided by the derivation (``cooperative.py``), which needs the arms' kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from .arm import ArmDescription, load_arm
from .expressions import ExpressionError, parse_expression
from .fields import (
    DescriptionError,
    FieldReader,
    Parameterization,
    exact_number,
    grasp_entries,
    is_number,
    quantity_entries,
    read_inertia,
    read_param_sets,
    read_parameterization,
)
from .files import read_toml, referenced_file
from .rotations import rot_axis
from .schema import (
    ARM_ENTRY_KEYS,
    COOPERATIVE_KEYS,
    FRICTION_KEYS,
    GRASP_KEYS,
    MAX_ANGLE,
    MAX_ARMS,
    MAX_FRICTION,
    MAX_GRAVITY,
    OBJECT_KEYS,
    POSE_KEYS,
)

GRASP_KINDS = {"rigid": 6, "point": 3}  # constraint equations per grasp
MOTIONS = {"free": 6, "translation": 3}  # coordinates of the object's pose


@dataclass
class ArmPlacement:
    name: str
    desc: ArmDescription
    file: str  # as written in the cooperative file
    origin: sp.Matrix  # base origin in the world frame (exact)
    yaw: sp.Expr  # base heading about the vertical (exact)

    @property
    def R(self) -> sp.Matrix:
        """World <- base rotation."""
        return rot_axis((0.0, 0.0, 1.0), self.yaw)

    @property
    def n(self) -> int:
        return self.desc.n


@dataclass
class Grasp:
    arm: int  # index into arms
    kind: str  # "rigid" | "point"
    at: sp.Matrix  # the grasp point in the object's frame


@dataclass
class ObjectSpec:
    mass: sp.Expr
    com: sp.Matrix  # in the object's frame
    inertia: dict[str, sp.Expr]  # about the CoM, object axes: xx, yy, zz, xy, xz, yz
    motion: str  # "free" | "translation"
    origin: sp.Matrix  # nominal position of the object's frame in the world frame
    R: sp.Matrix  # nominal world <- object rotation


@dataclass
class CooperativeDescription:
    path: Path
    name: str
    title: str
    gravity: float
    quantities: dict[sp.Symbol, sp.Rational]  # the arms' and the file's own, merged
    symbols: dict[str, sp.Symbol]
    arms: list[ArmPlacement]
    obj: ObjectSpec
    grasps: list[Grasp]  # grasps[i] belongs to arms[i]
    parameterization: Parameterization
    param_sets: dict[str, list[float]] = field(default_factory=dict)
    friction_mu: float | None = None
    sha256: str = ""

    def fail(self, where: str, value: Any, why: str) -> DescriptionError:
        """An error of the derivation about this file, in the readers' one-line form."""
        return FieldReader(self.path, {}, {}).fail(where, value, why)

    def numeric(self, e: sp.Expr) -> float:
        if isinstance(e, sp.Basic):
            return float(e.subs(self.quantities))
        return float(e)


def load_cooperative(path: str | Path) -> CooperativeDescription:
    """Parse and validate a cooperative description; raise :class:`DescriptionError` on any fault."""
    path = Path(path)
    data, sha256 = read_toml(path)
    return parse_cooperative(data, path, sha256)


def _angle(r: FieldReader, value: Any, where: str) -> sp.Expr:
    """An angle in radians: a number, or an expression such as "pi" or "pi/2" (kept exact), by the
    grammar of expressions.py with no quantities."""
    if isinstance(value, str):
        try:
            e = parse_expression(value, {})
        except ExpressionError as exc:
            raise r.fail(where, value, f"not an angle expression: {exc}") from None
    elif is_number(value):
        e = exact_number(float(value)) if isinstance(value, float) else sp.Integer(value)
    else:
        raise r.fail(where, value, "expected a number of radians or an expression of pi")
    if not abs(float(e)) <= MAX_ANGLE:
        raise r.fail(where, value, f"out of range: expected |angle| <= {MAX_ANGLE:.4f} rad (two turns)")
    return e


def _pose(r: FieldReader, table: Any, where: str) -> tuple[sp.Matrix, tuple[sp.Expr, sp.Expr, sp.Expr]]:
    if not isinstance(table, dict):
        raise r.fail(where, table, "expected a table with origin and rpy")
    r.keys(table, where, POSE_KEYS)
    origin = sp.Matrix(r.vec3(table, "origin", f"{where}.origin"))
    rpy = table.get("rpy", [0, 0, 0])
    if not isinstance(rpy, list) or len(rpy) != 3:
        raise r.fail(f"{where}.rpy", rpy, "expected 3 angles (roll, pitch, yaw)")
    angles = tuple(_angle(r, v, f"{where}.rpy[{i}]") for i, v in enumerate(rpy))
    return origin, angles  # type: ignore[return-value]


def _rotation(rpy: tuple[sp.Expr, sp.Expr, sp.Expr]) -> sp.Matrix:
    roll, pitch, yaw = rpy
    return rot_axis((0.0, 0.0, 1.0), yaw) * rot_axis((0.0, 1.0, 0.0), pitch) * rot_axis((1.0, 0.0, 0.0), roll)


def _merge_quantities(
    path: Path, own: Any, arms: list[ArmPlacement]
) -> tuple[dict[str, sp.Symbol], dict[sp.Symbol, sp.Rational]]:
    """Arms loaded from the same file share their quantities (identical arms share parameters);
    a name given two different values is an error, not a silent pick."""
    symbols: dict[str, sp.Symbol] = {}
    values: dict[sp.Symbol, sp.Rational] = {}
    origin: dict[str, str] = {}
    for arm in arms:
        for sym, val in arm.desc.quantities.items():
            if sym.name in symbols and values[symbols[sym.name]] != val:
                raise DescriptionError(
                    f"{path}: field 'arms' = {arm.file!r}: quantity {sym.name} = {float(val)} differs from "
                    f"{float(values[symbols[sym.name]])} in {origin[sym.name]}; rename one of them"
                )
            symbols[sym.name] = sym
            values[sym] = val
            origin[sym.name] = arm.file
    for key, value in quantity_entries(path, own):
        if key in symbols:
            raise DescriptionError(
                f"{path}: field 'quantities.{key}' = {float(value)!r}: the name is already a quantity of "
                f"{origin[key]}"
            )
        sym = sp.Symbol(key, real=True)
        symbols[key] = sym
        values[sym] = value
    return symbols, values


def parse_cooperative(data: dict, path: Path, sha256: str = "") -> CooperativeDescription:
    r0 = FieldReader(path, {}, {})
    r0.keys(data, "", COOPERATIVE_KEYS)
    kind = data.get("kind")
    if kind != "cooperative":
        raise r0.fail("kind", kind, "expected 'cooperative'")
    name = r0.name(data, "name", "name", system=True)
    title = r0.title(data, name)
    gravity = r0.real(
        data,
        "gravity",
        "gravity",
        0.0,
        MAX_GRAVITY,
        f"expected the magnitude of g along -z, a number >= 0 and <= {MAX_GRAVITY:g} (m/s^2)",
    )

    arms = _arms(r0, data, path, gravity)
    symbols, values = _merge_quantities(path, data.get("quantities", {}), arms)
    r = FieldReader(path, symbols, values)
    obj = _object(r, data)
    grasps = _grasps(r, data, arms)
    _check_mobility(r, arms, obj, grasps)

    param = read_parameterization(r, r.get(data, "parameters", "parameters"), 0)
    param_sets = read_param_sets(r, data.get("param_sets", {}), len(param.names))
    mu = None
    if "friction" in data:
        friction = r.table(data, "friction", "friction", FRICTION_KEYS)
        why = f"expected a friction coefficient > 0 and <= {MAX_FRICTION:g}"
        mu = r.real(friction, "mu", "friction.mu", 0.0, MAX_FRICTION, why)
        if mu == 0:
            raise r.fail("friction.mu", friction["mu"], "expected a friction coefficient > 0")
    return CooperativeDescription(
        path=path,
        name=name,
        title=title,
        gravity=gravity,
        quantities=values,
        symbols=symbols,
        arms=arms,
        obj=obj,
        grasps=grasps,
        parameterization=param,
        param_sets=param_sets,
        friction_mu=mu,
        sha256=sha256,
    )


def _arms(r: FieldReader, data: dict, path: Path, gravity: float) -> list[ArmPlacement]:
    arms = []
    for i, entry in enumerate(r.tables(data, "arms", "arms", MAX_ARMS)):
        where = f"arms[{i}]"
        r.keys(entry, where, ARM_ENTRY_KEYS)
        arm_name = r.name(entry, "name", f"{where}.name")
        file = r.get(entry, "description", f"{where}.description")
        desc = load_arm(referenced_file(r, path, file, f"{where}.description"))
        if abs(desc.gravity - gravity) > 0:
            raise r.fail(f"{where}.description", file, f"its gravity {desc.gravity} differs from {gravity}")
        origin, rpy = _pose(FieldReader(path, {}, {}), r.get(entry, "base", f"{where}.base"), f"{where}.base")
        if rpy[0] != 0 or rpy[1] != 0:
            # The arm was derived with gravity along its base's -z.
            raise r.fail(
                f"{where}.base.rpy", [str(a) for a in rpy], "only a turn about the vertical (yaw) is allowed"
            )
        arms.append(ArmPlacement(name=arm_name, desc=desc, file=file, origin=origin, yaw=rpy[2]))
    names = [a.name for a in arms]
    if len(set(names)) != len(names):
        raise r.fail("arms[].name", names, "arm names must be unique")
    return arms


def _object(r: FieldReader, data: dict) -> ObjectSpec:
    raw = r.table(data, "object", "object", OBJECT_KEYS)
    mass = r.mass(raw, "object.mass", positive=True)
    com = sp.Matrix(r.vec3(raw, "com", "object.com"))
    inertia = read_inertia(r, raw, "object.inertia")
    motion = raw.get("motion", "free")
    if not isinstance(motion, str) or motion not in MOTIONS:
        raise r.fail("object.motion", motion, f"expected one of {sorted(MOTIONS)}")
    origin, rpy = _pose(r, r.get(raw, "nominal", "object.nominal"), "object.nominal")
    return ObjectSpec(mass=mass, com=com, inertia=inertia, motion=motion, origin=origin, R=_rotation(rpy))


def _grasps(r: FieldReader, data: dict, arms: list[ArmPlacement]) -> list[Grasp]:
    names = [a.name for a in arms]
    by_arm: dict[int, Grasp] = {}
    for where, entry, k, kind in grasp_entries(r, data, names, GRASP_KEYS, GRASP_KINDS, MAX_ARMS):
        by_arm[k] = Grasp(arm=k, kind=kind, at=sp.Matrix(r.vec3(entry, "at", f"{where}.at")))
    return [by_arm[k] for k in range(len(arms))]


def mobility(arms: list[ArmPlacement], obj: ObjectSpec, grasps: list[Grasp]) -> int:
    """Degrees of freedom of the closed chain when its constraints are independent (Gruebler)."""
    coords = sum(a.n for a in arms) + MOTIONS[obj.motion]
    return coords - sum(GRASP_KINDS[g.kind] for g in grasps)


def _check_mobility(r: FieldReader, arms: list[ArmPlacement], obj: ObjectSpec, grasps: list[Grasp]) -> None:
    """The reduced coordinates are the first arm's joints, so the chain must have exactly n_1 DoF,
    and the object's pose must follow from the first arm's joints alone."""
    n1 = arms[0].n
    dof = mobility(arms, obj, grasps)
    kinds = [f"{arms[g.arm].name}: {g.kind}" for g in grasps]
    counted = (
        f"{' + '.join(str(a.n) for a in arms)} arm joints + {MOTIONS[obj.motion]} object coordinates "
        f"({obj.motion}) - {' - '.join(str(GRASP_KINDS[g.kind]) for g in grasps)} grasp constraints = {dof}"
    )
    if dof < n1:
        raise r.fail(
            "grasps",
            kinds,
            f"over-constrains the chain: {counted} degrees of freedom, fewer than the {n1} joints of "
            f"arm {arms[0].name!r} (a {min(a.n for a in arms)}-DoF arm cannot hold its part rigidly "
            "and still follow the others)",
        )
    if dof > n1:
        hint = '; state the object\'s motion (object.motion = "translation")' if obj.motion == "free" else ""
        raise r.fail(
            "grasps",
            kinds,
            f"leaves an uncontrolled coupled motion: {counted} degrees of freedom, more than the {n1} "
            f"joints of arm {arms[0].name!r}{hint}",
        )
    if grasps[0].kind != "rigid" and obj.motion != "translation":
        raise r.fail(
            "grasps[0].type",
            grasps[0].kind,
            f"the object's orientation does not follow from the joints of arm {arms[0].name!r}: "
            "its grasp must be rigid or the object's motion 'translation'",
        )
    for g in grasps[1:]:
        arm = arms[g.arm]
        if g.kind != "point" or arm.n != 3:
            raise r.fail(
                f"grasps[{g.arm}].type",
                g.kind,
                f"arm {arm.name!r} ({arm.n} joints) must follow the object through a point contact "
                "with 3 joints (its 3 joints solve the 3 contact equations)",
            )


def rotation_numeric(R: sp.Matrix) -> np.ndarray:
    return np.array(R.evalf(), dtype=float)
