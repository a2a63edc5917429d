"""Reading a URDF file into plain links and joints, validated: the tree, the numbers, the joint kinds.

The XML is parsed by defusedxml (no DTD, hence no entity expansion and no external entity read:
a URDF needs neither) and interpreted by ``urdf_parser_py``, ROS's reference Python parser of the
format. Visual, collision, transmission and simulator elements are ignored. Every error is one line
naming the file and the link or joint.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .arm import JointLimits
from .fields import DescriptionError, check_inertia
from .rigid import Body, Placement

MAX_BYTES = 32 * 1024 * 1024  # robot descriptions are kilobytes; this bounds what a file can cost
MOVING = ("revolute", "continuous", "prismatic")
KNOWN = (*MOVING, "fixed", "floating", "planar")


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str  # one of KNOWN
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: np.ndarray  # unit, in the joint frame
    limits: JointLimits | None
    mimic: str | None  # the joint this one mimics

    @property
    def origin(self) -> Placement:
        return Placement.of(self.xyz, self.rpy)


@dataclass(frozen=True)
class UrdfInertial:
    body: Body  # in the link's frame
    values: dict[str, float]  # mass and ixx ... iyz as the file gives them


@dataclass
class UrdfRobot:
    path: Path
    name: str
    sha256: str
    inertials: dict[str, UrdfInertial | None]  # link name -> its inertial, None where it has none
    joints: dict[str, UrdfJoint]
    root: str
    parent_joint: dict[str, str]  # child link -> the joint above it
    child_joints: dict[str, list[str]]  # link -> the joints below it, in file order

    def fail(self, why: str) -> DescriptionError:
        return DescriptionError(f"{self.path}: {why}")

    def body(self, link: str) -> Body | None:
        """A link's body, checked to be physical: only the links an arm carries need to be (Pinocchio
        takes any numbers; the derivation and its TOML reader take physical bodies only)."""
        inertial = self.inertials[link]
        if inertial is None:
            return None
        v = inertial.values
        if v["mass"] < 0:
            raise self.fail(f"link '{link}' <mass> = {v['mass']}: mass must be >= 0")
        tensor = {k[1:]: x for k, x in v.items() if k != "mass"}
        check_inertia(_Reporter(self.path), f"link '{link}' <inertia>", tensor, tensor)
        return inertial.body


class _Reporter:
    """What fields.check_inertia reports through, worded for a URDF."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, where: str, value: object, why: str) -> DescriptionError:
        return DescriptionError(f"{self.path}: {where} {value}: {why}")


def read_urdf(path: str | Path) -> UrdfRobot:
    """Parse and validate a URDF file; raise :class:`DescriptionError` on any fault."""
    path = Path(path)
    raw = _read_bytes(path)
    robot = _parse(path, raw)
    bodies = {}
    for link in robot.links:
        if link.name in bodies:
            raise DescriptionError(f"{path}: link '{link.name}' is defined twice")
        bodies[link.name] = _inertial(path, link)
    joints: dict[str, UrdfJoint] = {}
    for j in robot.joints:
        if j.name in joints:
            raise DescriptionError(f"{path}: joint '{j.name}' is defined twice")
        joints[j.name] = _joint(path, j, bodies)
    parent_joint, child_joints = _tree(path, bodies, joints)
    roots = [name for name in bodies if name not in parent_joint]
    if not bodies:
        raise DescriptionError(f"{path}: the file defines no <link>")
    if len(roots) != 1:
        raise DescriptionError(f"{path}: expected one root link, found {len(roots)}: {roots[:5]}")
    unreachable = set(bodies) - set(_below(roots[0], joints, child_joints))
    if unreachable:
        raise DescriptionError(f"{path}: link '{sorted(unreachable)[0]}' is on a cycle of joints")
    name = robot.name if isinstance(robot.name, str) else ""
    return UrdfRobot(
        path, name, hashlib.sha256(raw).hexdigest(), bodies, joints, roots[0], parent_joint, child_joints
    )


def _read_bytes(path: Path) -> bytes:
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise DescriptionError(f"{path}: {size} bytes, more than a URDF needs (at most {MAX_BYTES})")
        return path.read_bytes()
    except OSError as exc:
        raise DescriptionError(f"{path}: cannot read: {exc.strerror}") from None


@contextmanager
def _strict_duplicates() -> Iterator[list[str]]:
    """urdf_parser_py reports a repeated element (two <inertial> in a link, two <origin> in a
    joint) through a module-level hook and keeps one of them; here that is an error. Unknown tags
    and attributes (simulator and vendor extensions) are allowed."""
    from urdf_parser_py.xml_reflection import core

    found: list[str] = []
    previous = core.on_error
    core.on_error = lambda message: found.append(message) if "multiple times" in message else None
    try:
        yield found
    finally:
        core.on_error = previous


def _parse(path: Path, raw: bytes):
    import defusedxml.ElementTree as safe_xml
    from defusedxml import DefusedXmlException
    from urdf_parser_py import urdf
    from urdf_parser_py.xml_reflection import core

    # defusedxml refuses a DTD in any encoding; the byte check words the common case plainly.
    if b"<!doctype" in raw.lower() or b"<!entity" in raw.lower():
        raise DescriptionError(f"{path}: DTD and entity declarations are not accepted in a URDF")
    try:
        node = safe_xml.fromstring(raw, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException:
        raise DescriptionError(f"{path}: DTD and entity declarations are not accepted in a URDF") from None
    except safe_xml.ParseError as exc:
        raise DescriptionError(f"{path}: not well-formed XML: {exc}") from None
    if node.tag != "robot":
        raise DescriptionError(f"{path}: the root element is <{node.tag}>, expected <robot>")
    node = _kinematics_only(node)
    _check_repeated(path, node)
    with _strict_duplicates() as repeated:
        try:
            robot = urdf.Robot.from_xml(node, core.Path("robot"))
        except Exception as exc:  # the parser raises ParseError, AssertionError, ValueError, ...
            why = " ".join(str(exc).split())
            raise DescriptionError(f"{path}: not a valid URDF: {why}") from None
    if repeated:
        raise DescriptionError(f"{path}: not a valid URDF: {' '.join(repeated[0].split())}")
    return robot


def _kinematics_only(node):
    """The <robot> with its links (less visual and collision elements) and joints only: materials,
    transmissions, meshes and simulator tags play no part in the dynamics, and the parser would
    refuse some that other tools accept (a texture without a file, a transmission of another
    schema)."""
    from xml.etree.ElementTree import Element

    robot = Element("robot", {"name": node.get("name", "")})
    for child in node:
        if child.tag == "joint":
            robot.append(child)
        elif child.tag == "link":
            link = Element("link", dict(child.attrib))
            link.extend(e for e in child if e.tag not in ("visual", "collision"))
            robot.append(link)
    return robot


# Elements a link, an inertial or a joint holds at most once.
SINGLE = {
    "link": ("inertial",),
    "inertial": ("origin", "mass", "inertia"),
    "joint": ("origin", "axis", "parent", "child", "limit", "mimic"),
}


def _check_repeated(path: Path, node) -> None:
    """A repeated element is ambiguous (urdf_parser_py would keep one of them): refuse it, naming
    the link or joint."""
    for kind in ("link", "joint"):
        for element in node.findall(kind):
            where = f"{kind} '{element.get('name')}'"
            for parent in [element] + (element.findall("inertial") if kind == "link" else []):
                for tag in SINGLE[parent.tag]:
                    if len(parent.findall(tag)) > 1:
                        raise DescriptionError(f"{path}: {where} has more than one <{tag}> in <{parent.tag}>")


def _numbers(path: Path, where: str, values, count: int) -> tuple[float, ...]:
    out = tuple(float(v) for v in values) if values is not None else ()
    if len(out) != count or not all(math.isfinite(v) for v in out):
        raise DescriptionError(f"{path}: {where} = {list(values or [])}: expected {count} finite numbers")
    return out


def _inertial(path: Path, link) -> UrdfInertial | None:
    inertial = link.inertial
    if inertial is None:
        return None
    where = f"link '{link.name}'"
    (mass,) = _numbers(path, f"{where} <mass>", [inertial.mass], 1)
    origin = inertial.origin
    xyz = _numbers(path, f"{where} <inertial><origin xyz>", origin.xyz if origin else [0, 0, 0], 3)
    rpy = _numbers(path, f"{where} <inertial><origin rpy>", origin.rpy if origin else [0, 0, 0], 3)
    i = inertial.inertia
    keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    v = dict(
        zip(keys, _numbers(path, f"{where} <inertia>", [getattr(i, k) for k in keys] if i else [0] * 6, 6))
    )
    tensor = np.array(
        [[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]]
    )
    # The inertial frame may be turned: the tensor is given in its axes, the body is kept in the link's.
    body = Body(mass, np.zeros(3), tensor).moved(Placement.of(xyz, rpy))
    return UrdfInertial(body, {"mass": mass, **v})


def _joint(path: Path, j, bodies: dict) -> UrdfJoint:
    where = f"joint '{j.name}'"
    if j.type not in KNOWN:
        raise DescriptionError(f"{path}: {where} has type '{j.type}', expected one of {list(KNOWN)}")
    for end, link in (("parent", j.parent), ("child", j.child)):
        if link not in bodies:
            raise DescriptionError(f"{path}: {where}: {end} link '{link}' is not defined")
    origin = j.origin
    xyz = _numbers(path, f"{where} <origin xyz>", origin.xyz if origin else [0, 0, 0], 3)
    rpy = _numbers(path, f"{where} <origin rpy>", origin.rpy if origin else [0, 0, 0], 3)
    axis = np.array(_numbers(path, f"{where} <axis xyz>", j.axis if j.axis is not None else [1, 0, 0], 3))
    norm = float(np.linalg.norm(axis))
    if j.type in (*MOVING, "planar") and norm < 1e-12:
        raise DescriptionError(f"{path}: {where} <axis xyz> = {axis.tolist()}: the axis has no length")
    if norm >= 1e-12:
        axis = axis / norm
    return UrdfJoint(
        name=j.name,
        type=j.type,
        parent=j.parent,
        child=j.child,
        xyz=xyz,  # type: ignore[arg-type]
        rpy=rpy,  # type: ignore[arg-type]
        axis=axis,
        limits=_limits(path, where, j),
        mimic=j.mimic.joint if j.mimic is not None else None,
    )


def _limits(path: Path, where: str, j) -> JointLimits | None:
    if j.limit is None:
        return None
    raw = {k: getattr(j.limit, k, None) for k in ("lower", "upper", "velocity", "effort")}
    if j.type == "continuous":  # URDF ignores a continuous joint's position limits
        raw["lower"] = raw["upper"] = None
    values = {}
    for key, value in raw.items():
        if value is not None:
            (values[key],) = _numbers(path, f"{where} <limit {key}>", [value], 1)
    if "lower" in values and "upper" in values and values["lower"] > values["upper"]:
        raise DescriptionError(f"{path}: {where} <limit>: lower {values['lower']} > upper {values['upper']}")
    return JointLimits(**values)


def _tree(path: Path, bodies: dict, joints: dict[str, UrdfJoint]) -> tuple[dict, dict]:
    parent_joint: dict[str, str] = {}
    child_joints: dict[str, list[str]] = {name: [] for name in bodies}
    for j in joints.values():
        if j.child in parent_joint:
            raise DescriptionError(
                f"{path}: link '{j.child}' is the child of two joints, "
                f"'{parent_joint[j.child]}' and '{j.name}'"
            )
        parent_joint[j.child] = j.name
        child_joints[j.parent].append(j.name)
    return parent_joint, child_joints


def _below(link: str, joints: dict[str, UrdfJoint], child_joints: dict[str, list[str]]) -> list[str]:
    """The link and every link below it, parents before children."""
    out, stack = [], [link]
    while stack:
        name = stack.pop()
        out.append(name)
        stack.extend(joints[j].child for j in reversed(child_joints[name]))
    return out
