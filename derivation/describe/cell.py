"""Read and validate a cell description (``kind = "cell"``): two real arms carrying one object.

    kind = "cell"
    name = "two-ur5"
    gravity = 9.81                       # optional: the arms' own (a URDF's is 9.81)

    [[arms]]
    name = "left"
    package = "example-robot-data"       # a URDF an installed package ships ...
    file = "robots/ur_description/urdf/ur5_robot.urdf"
    tip = "tool0"                        # ... with the chain to take: root (base link), tip, lock
    # description = "my_arm.toml"        # or a file next to this one: an arm TOML, a kind = "urdf"
    #                                    # reference, or a .urdf (then root, tip, lock apply to it)
    base = { origin = [0, 0, 0], rpy = [0, 0, 0] }   # world pose of the arm's base (yaw only)
    seed = [0, -1.2, 1.8, -2.2, -1.57, 0]            # joints near the nominal pose (picks the branch)
    posture = ["panda_joint3"]           # a redundant arm's joints that become coordinates

    [object]
    mass = 2.0
    com = [0, 0, 0]                      # object frame
    inertia = { xx = 0.0083, yy = 0.0167, zz = 0.0217 }  # about the CoM, object axes
    nominal = { origin = [0.5, 0, 0.3], rpy = [0, 0, 0] }

    [[grasps]]
    arm = "left"
    type = "rigid"                       # or "point": a spherical contact at the tool point
    at = [-0.15, 0, 0]                   # the tool frame's origin in the object frame
    rpy = [0, "pi/2", 0]                 # rigid: the tool frame's orientation in the object frame

Why a kind of its own and not more keys of ``kind = "cooperative"``: that description's coordinates
are the first arm's joints and its rules (identical TOML arms with yaw-only bases, followers that
close by point contacts with three joints) are those of that reduction; a cell's coordinates are
the object's pose and postures, its arms are real robots read from their URDFs with chains, seeds
and posture joints, and its grasps have full poses. The tables it shares (``object``, ``grasps``,
the base poses) are read the same way. The paper's own layout stays a cooperative description: its
object only translates, a restriction the paper states and no grasp imposes (two point contacts
leave the spin about their line free, which a cell refuses); notebook 6 shows that the object-space
model with the paper's arms and grasps is that system's X, C_r and G_r in other coordinates.

What this module decides from the file alone: the fields, two arms with one grasp each, and the
count of the closed chain's motion: each arm's joints minus its grasp's equations (6 rigid, 3
point) must be its posture joints, so an arm that cannot hold its grasp (a 3-DoF arm, rigidly) is
over-constrained and a redundant arm without named posture joints leaves a motion no coordinate
describes. Reach, singular nominal poses and an object motion that no grasp acts on (two point
contacts: the spin about the line through them) need the arms' kinematics: ``derive/object_cell.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .arm import ArmDescription, load_arm
from .expressions import ExpressionError, parse_expression
from .fields import DescriptionError, FieldReader, grasp_entries, is_number, read_inertia, read_param_sets
from .files import description_kind, read_toml, referenced_file
from .rotations import rot_rpy
from .schema import MAX_ANGLE, MAX_GRAVITY, POSE_KEYS
from .urdf import load_urdf
from .urdf_reference import load_urdf_reference, parse_urdf_reference

CELL_KEYS = ("kind", "name", "title", "gravity", "arms", "object", "grasps", "param_sets")
CELL_ARM_KEYS = ("name", "description", "package", "file", "root", "tip", "lock", "base", "seed", "posture")
CELL_OBJECT_KEYS = ("mass", "com", "inertia", "nominal")
CELL_GRASP_KEYS = ("arm", "type", "at", "rpy")
GRASP_ROWS = {"rigid": 6, "point": 3}  # constraint equations per grasp
CHAIN_KEYS = ("root", "tip", "lock")


@dataclass
class CellArm:
    name: str
    desc: ArmDescription
    source: str  # as the file names it
    origin: np.ndarray  # base origin, world
    yaw: float  # base heading about the vertical (rad)
    seed: np.ndarray  # joints near the nominal pose
    posture: list[int]  # joints that are coordinates of the cell
    files: list[Path] = field(default_factory=list)  # what it was read from
    package_urdf: str = ""  # "package:file" of the URDF an installed package ships, if it is one

    @property
    def n(self) -> int:
        return self.desc.n

    @property
    def joint_names(self) -> list[str]:
        return [link.joint_name or link.name for link in self.desc.links]


@dataclass
class CellGrasp:
    arm: int
    kind: str  # "rigid" | "point"
    at: np.ndarray  # the tool frame's origin in the object frame
    R: np.ndarray  # the tool frame's orientation in the object frame (identity for a point)
    rpy: tuple[float, float, float]


@dataclass
class CellObject:
    mass: float
    com: np.ndarray  # object frame
    inertia: np.ndarray  # 3 x 3 about the CoM, object axes
    origin: np.ndarray  # nominal position of the object frame, world
    R: np.ndarray  # nominal world <- object rotation
    rpy: tuple[float, float, float]


@dataclass
class CellDescription:
    path: Path
    name: str
    title: str
    gravity: float
    arms: list[CellArm]
    obj: CellObject
    grasps: list[CellGrasp]  # grasps[i] belongs to arms[i]
    param_sets: dict[str, list[float]]
    sha256: str = ""

    def fail(self, where: str, value: Any, why: str) -> DescriptionError:
        """An error of the derivation about this file, in the readers' one-line form."""
        return FieldReader(self.path, {}, {}).fail(where, value, why)

    def files(self) -> list[Path]:
        """The files the arms were read from (what the derivation depends on besides this one)."""
        return [f for a in self.arms for f in a.files]


def load_cell(path: str | Path) -> CellDescription:
    """Parse and validate a cell description; raise :class:`DescriptionError` on any fault."""
    path = Path(path)
    data, sha256 = read_toml(path)
    return parse_cell(data, path, sha256)


def angle(r: FieldReader, value: Any, where: str) -> float:
    """Radians: a number or an expression of pi ("pi/2")."""
    if isinstance(value, str):
        try:
            x = float(parse_expression(value, {}))
        except ExpressionError as exc:
            raise r.fail(where, value, f"not an angle expression: {exc}") from None
    elif is_number(value):
        x = float(value)
    else:
        raise r.fail(where, value, "expected a number of radians or an expression of pi")
    if not abs(x) <= MAX_ANGLE:
        raise r.fail(where, value, f"out of range: expected |angle| <= {MAX_ANGLE:.4f} rad (two turns)")
    return x


def read_rpy(r: FieldReader, table: dict, where: str) -> tuple[float, float, float]:
    rpy = table.get("rpy", [0, 0, 0])
    if not isinstance(rpy, list) or len(rpy) != 3:
        raise r.fail(where, rpy, "expected 3 angles (roll, pitch, yaw)")
    return tuple(angle(r, v, f"{where}[{i}]") for i, v in enumerate(rpy))  # type: ignore[return-value]


def read_pose(r: FieldReader, table: Any, where: str) -> tuple[np.ndarray, tuple[float, float, float]]:
    if not isinstance(table, dict):
        raise r.fail(where, table, "expected a table with origin and rpy")
    r.keys(table, where, POSE_KEYS)
    origin = np.array([r.number(e) for e in r.vec3(table, "origin", f"{where}.origin")])
    return origin, read_rpy(r, table, f"{where}.rpy")


def rotation(rpy: tuple[float, float, float]) -> np.ndarray:
    return np.array(rot_rpy(rpy).evalf(), dtype=float)


def parse_cell(data: dict, path: Path, sha256: str = "") -> CellDescription:
    r = FieldReader(path, {}, {})
    r.keys(data, "", CELL_KEYS)
    if data.get("kind") != "cell":
        raise r.fail("kind", data.get("kind"), "expected 'cell'")
    name = r.name(data, "name", "name", system=True)
    title = r.title(data, name)
    arms = [read_arm(r, path, entry, i) for i, entry in enumerate(r.tables(data, "arms", "arms", 2))]
    if len(arms) != 2:
        raise r.fail("arms", f"{len(arms)} entry", "a cell has two arms")
    if arms[0].name == arms[1].name:
        raise r.fail("arms[1].name", arms[1].name, "arm names must be unique")
    own = {a.desc.gravity for a in arms}
    why = f"expected the magnitude of g along -z, >= 0 and <= {MAX_GRAVITY:g} (m/s^2)"
    gravity = r.real(data, "gravity", "gravity", 0.0, MAX_GRAVITY, why, default=arms[0].desc.gravity)
    if own != {gravity}:
        raise r.fail("gravity", gravity, f"the arms' descriptions have gravity {sorted(own)}")
    obj = read_object(r, data)
    grasps = read_grasps(r, data, arms)
    check_motion(r, arms, grasps)
    n_params = sum(len(a.desc.parameterization.names) for a in arms) + 10
    param_sets = read_param_sets(r, data.get("param_sets", {}), n_params)
    return CellDescription(path, name, title, gravity, arms, obj, grasps, param_sets, sha256)


def read_chain(r: FieldReader, entry: dict, where: str) -> tuple[str | None, str | None, dict[str, float]]:
    """(root link, tip link, locked joints) of a URDF chain, as ``coopgen derive`` takes them."""
    links = {}
    for key in ("root", "tip"):
        value = entry.get(key)
        if value is not None and not isinstance(value, str):
            raise r.fail(f"{where}.{key}", value, "expected a link name")
        links[key] = value
    lock = entry.get("lock", {})
    if not isinstance(lock, dict) or not all(is_number(v) for v in lock.values()):
        raise r.fail(f"{where}.lock", lock, "expected a table of joint = value (rad or m)")
    return links["root"], links["tip"], {str(k): float(v) for k, v in lock.items()}


def arm_description(
    r: FieldReader, path: Path, entry: dict, where: str
) -> tuple[ArmDescription, str, list[Path], str]:
    """The arm a cell's entry names: (its description, how the file names it, the files read, the
    "package:file" of its URDF when an installed package ships it)."""
    root, tip, locks = read_chain(r, entry, where)
    chain = [k for k in CHAIN_KEYS if k in entry]
    if "description" in entry:
        file = entry["description"]
        if "package" in entry or "file" in entry:
            raise r.fail(f"{where}.description", file, "give either description, or package and file")
        target = referenced_file(r, path, file, f"{where}.description")
        if target.suffix.lower() == ".urdf":
            return load_urdf(target, root, tip, locks), str(file), [target], ""
        if chain:
            raise r.fail(
                f"{where}.{chain[0]}", entry[chain[0]], "root, tip and lock select a chain of a URDF"
            )
        kind = description_kind(target)
        if kind == "arm":
            return load_arm(target), str(file), [target], ""
        if kind != "urdf":
            raise r.fail(f"{where}.description", file, f"a {kind} description is not an arm")
        ref = load_urdf_reference(target)
        urdf = ref.locate()
        desc = load_urdf(urdf, ref.base, ref.tip, dict(ref.locks), ref.name)
        return desc, str(file), [target, urdf], f"{ref.package}:{ref.file}"
    if "package" not in entry:
        raise DescriptionError(f"{path}: field '{where}.description' is missing (or give package and file)")
    raw = {"name": entry["name"].lower(), "package": entry["package"], "file": entry.get("file")}
    ref = parse_urdf_reference(raw, path, where)
    urdf = ref.locate()
    source = f"{ref.package}:{ref.file}"
    return load_urdf(urdf, root, tip, locks), source, [urdf], source


def read_arm(r: FieldReader, path: Path, entry: dict, i: int) -> CellArm:
    where = f"arms[{i}]"
    r.keys(entry, where, CELL_ARM_KEYS)
    name = r.name(entry, "name", f"{where}.name")
    desc, source, files, package_urdf = arm_description(r, path, entry, where)
    origin, rpy = read_pose(r, r.get(entry, "base", f"{where}.base"), f"{where}.base")
    if rpy[0] != 0 or rpy[1] != 0:
        # the arm is derived with gravity along its base's -z
        raise r.fail(f"{where}.base.rpy", list(rpy), "only a turn about the vertical (yaw) is allowed")
    seed = r.get(entry, "seed", f"{where}.seed")
    if not isinstance(seed, list) or len(seed) != desc.n or not all(is_number(v) for v in seed):
        raise r.fail(f"{where}.seed", seed, f"expected {desc.n} joint values (the arm has {desc.n} joints)")
    arm = CellArm(name, desc, source, origin, rpy[2], np.array(seed, dtype=float), [], files, package_urdf)
    names = r.get(entry, "posture", f"{where}.posture", [])
    if (
        not isinstance(names, list)
        or not all(isinstance(x, str) for x in names)
        or len(set(names)) != len(names)
    ):
        raise r.fail(f"{where}.posture", names, "expected a list of distinct joint names")
    for k, joint in enumerate(names):
        if joint not in arm.joint_names:
            raise r.fail(
                f"{where}.posture[{k}]", joint, f"no such joint (the arm's joints: {arm.joint_names})"
            )
    arm.posture = sorted(arm.joint_names.index(j) for j in names)
    return arm


def read_object(r: FieldReader, data: dict) -> CellObject:
    raw = r.table(data, "object", "object", CELL_OBJECT_KEYS)
    mass = r.number(r.mass(raw, "object.mass", positive=True))
    com = np.array([r.number(e) for e in r.vec3(raw, "com", "object.com")])
    i = {k: r.number(v) for k, v in read_inertia(r, raw, "object.inertia").items()}
    inertia = np.array(
        [[i["xx"], i["xy"], i["xz"]], [i["xy"], i["yy"], i["yz"]], [i["xz"], i["yz"], i["zz"]]]
    )
    origin, rpy = read_pose(r, r.get(raw, "nominal", "object.nominal"), "object.nominal")
    return CellObject(mass, com, inertia, origin, rotation(rpy), rpy)


def read_grasps(r: FieldReader, data: dict, arms: list[CellArm]) -> list[CellGrasp]:
    names = [a.name for a in arms]
    by_arm: dict[int, CellGrasp] = {}
    for where, entry, k, kind in grasp_entries(r, data, names, CELL_GRASP_KEYS, GRASP_ROWS, 2):
        if kind == "point" and "rpy" in entry:
            raise r.fail(f"{where}.rpy", entry["rpy"], "a point contact has no orientation")
        at = np.array([r.number(e) for e in r.vec3(entry, "at", f"{where}.at")])
        rpy = read_rpy(r, entry, f"{where}.rpy")
        by_arm[k] = CellGrasp(k, kind, at, rotation(rpy), rpy)
    return [by_arm[k] for k in range(len(arms))]


def check_motion(r: FieldReader, arms: list[CellArm], grasps: list[CellGrasp]) -> None:
    """Each arm's joints = its grasp's equations + its posture joints (see the module docstring)."""
    for i, (arm, g) in enumerate(zip(arms, grasps)):
        rows = GRASP_ROWS[g.kind]
        if arm.n < rows:
            raise r.fail(
                f"grasps[{i}].type",
                g.kind,
                f"over-constrains the chain: arm {arm.name!r} has {arm.n} joints and a {g.kind} grasp "
                f"imposes {rows} equations on its tool frame",
            )
        extra = arm.n - rows
        if len(arm.posture) != extra:
            named = [arm.joint_names[j] for j in arm.posture]
            raise r.fail(
                f"arms[{i}].posture",
                named,
                f"arm {arm.name!r} has {arm.n} joints and a {g.kind} grasp ({rows} equations): its "
                f"{extra} remaining motion(s) need exactly {extra} posture joint(s), or the closed chain "
                "has a motion no coordinate describes"
                if len(arm.posture) < extra
                else f"arm {arm.name!r} has {arm.n} joints and a {g.kind} grasp ({rows} equations): only "
                f"{extra} posture joint(s) are free; the others are fixed by the grasp",
            )
