"""A serial arm from a URDF file: the chain of moving joints from a base link to a tip link, with
every link that fixed (or locked) joints hold together merged into one body.

Merge rules:

* the bodies are the child links of the moving joints (revolute, continuous, prismatic), each
  with every link hanging off it through fixed or locked joints (side branches included): their
  masses add, the centre of mass is the mass-weighted mean, and each inertia is turned into the
  body's axes and moved to the common centre of mass (parallel axis theorem);
* a joint's placement is its origin composed after the fixed joints between the previous body's
  frame and it; above the first moving joint that is the path from the base link (whose frame is
  the base frame, gravity along its -z); whatever else hangs off the base is not moved by the arm
  and is dropped, as are the links above the base;
* the tool frame is the tip link's frame in the last body's frame (the last moving joint's child
  when no tip is given);
* a locked joint is a fixed joint at the given value (radians or metres); links without an
  <inertial> are massless.

Numbers are the float64 values of the file (and of the merge), entered exactly as their shortest
decimal form (``0.089159`` -> 89159/1000000), so a TOML export reads back to the same description;
90-degree turns stay exact in the derivation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp

from .arm import ArmDescription, JointLimits, Link
from .fields import FieldReader, read_parameterization
from .names import as_identifier, name_problem
from .rigid import Body, Placement, axis_rotation, cleaned, matrix_rpy, rpy_matrix
from .rotations import exact
from .urdf_read import MOVING, UrdfJoint, UrdfRobot, read_urdf

GRAVITY = 9.81  # m/s^2 along -z of the base frame, as Pinocchio and the simulators take it


@dataclass
class UrdfArm(ArmDescription):
    """An arm read from a URDF, with what it was made of (for the TOML export's comments)."""

    joint_names: list[str] = field(default_factory=list)  # the moving joint of each link
    merged: list[list[str]] = field(default_factory=list)  # per link, the URDF links it holds
    base_link: str = ""
    tip_link: str = ""
    locks: dict[str, float] = field(default_factory=dict)


def load_urdf(
    path: str | Path,
    base: str | None = None,
    tip: str | None = None,
    locks: Mapping[str, float] | None = None,
    name: str | None = None,
) -> UrdfArm:
    """The serial arm from ``base`` (default: the root link) to ``tip`` (default: the end of the one
    chain of moving joints), with the ``locks`` joints frozen at their values."""
    robot = read_urdf(path)
    locks = dict(locks or {})
    _check_locks(robot, locks)
    base = base if base is not None else robot.root
    if base not in robot.inertials:
        raise robot.fail(f"--base link '{base}' is not in the file")
    if tip is None:
        tip = _single_chain_tip(robot, base, locks)
    elif tip not in robot.inertials:
        raise robot.fail(f"--tip link '{tip}' is not in the file")
    path_joints = _path(robot, base, tip)
    moving = [j for j in path_joints if _held(robot.joints[j], locks) is None]
    if not moving:
        raise robot.fail(f"no moving joint between link '{base}' and link '{tip}'")
    for j in moving:
        _check_supported(robot, robot.joints[j])
    frames = [
        _rigid_body(robot, robot.joints[j].child, moving[k + 1] if k + 1 < len(moving) else None, locks, tip)
        for k, j in enumerate(moving)
    ]
    prefixes = [_prefix(robot, path_joints[: path_joints.index(moving[0])], locks)]
    prefixes += [frames[k][robot.joints[moving[k + 1]].parent] for k in range(len(moving) - 1)]
    links = [_link(robot, robot.joints[j], prefix, body) for j, prefix, body in zip(moving, prefixes, frames)]
    _check_unique_names(robot, moving, links)
    _check_moves_inertia(robot, moving, links)
    tool = frames[-1][tip]
    system = _system_name(robot, name)
    return UrdfArm(
        path=robot.path,
        name=system,
        title=f"{robot.name or system} (URDF {robot.path.name})",
        gravity=GRAVITY,
        quantities={},
        links=links,
        tool_link=len(links) - 1,
        tool_point=_exact3(cleaned(tool.p)),
        parameterization=read_parameterization(FieldReader(robot.path, {}, {}), None, len(links)),
        sha256=robot.sha256,
        tool_rpy=_rpy(
            tool, robot.joints[robot.parent_joint[tip]].rpy if tip != links[-1].name else (0.0, 0.0, 0.0)
        ),
        joint_names=moving,
        merged=[list(f) for f in frames],
        base_link=base,
        tip_link=tip,
        locks=locks,
    )


def _system_name(robot: UrdfRobot, name: str | None) -> str:
    """The robot's name unless ``name`` is given; it names folders and files, so it is plain."""
    if name is None and not robot.name:
        raise robot.fail("the <robot> element has no name: give the system one with --name")
    if name is not None:
        why = name_problem(name, system=True)
        if why is not None:
            raise robot.fail(f"--name {name!r}: {why}")
        return name
    system = as_identifier(robot.name, system=True)
    if system is None:
        raise robot.fail(f"the robot name {robot.name!r} cannot name a system: give one with --name")
    return system


def _check_unique_names(robot: UrdfRobot, moving: list[str], links: list[Link]) -> None:
    """Link names become identifiers (``shoulder-link`` -> ``shoulder_link``); two that meet are an
    error, not a silent merge of their names."""
    seen: dict[str, str] = {}
    for joint, link in zip(moving, links):
        original = robot.joints[joint].child
        if link.name in seen:
            raise robot.fail(f"links {seen[link.name]!r} and {original!r} both become the name {link.name!r}")
        seen[link.name] = original


def _check_locks(robot: UrdfRobot, locks: dict[str, float]) -> None:
    for joint, value in locks.items():
        if joint not in robot.joints:
            raise robot.fail(f"--lock {joint}: no joint '{joint}' in the file")
        j = robot.joints[joint]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise robot.fail(f"--lock {joint}={value!r}: expected a finite number")
        if j.type == "fixed":
            raise robot.fail(f"--lock {joint}: joint '{joint}' is fixed already")
        if j.type in ("floating", "planar") and value != 0:
            raise robot.fail(f"--lock {joint}={value}: a {j.type} joint can be locked only at 0 (its origin)")
        lim = j.limits
        if lim is not None and lim.lower is not None and lim.upper is not None:
            if not lim.lower <= value <= lim.upper:
                raise robot.fail(
                    f"--lock {joint}={value}: outside the joint's limits [{lim.lower}, {lim.upper}]"
                )


def _held(j: UrdfJoint, locks: dict[str, float]) -> Placement | None:
    """Where a fixed or locked joint holds its child; None for a joint that moves."""
    if j.name in locks:
        value = float(locks[j.name])
        if j.type in ("revolute", "continuous"):
            return j.origin.then(Placement(axis_rotation(j.axis, value), np.zeros(3)))
        if j.type == "prismatic":
            return j.origin.then(Placement(np.eye(3), j.axis * value))
        return j.origin  # floating or planar, at 0
    return j.origin if j.type == "fixed" else None


def _check_supported(robot: UrdfRobot, j: UrdfJoint) -> None:
    if j.type not in MOVING:
        raise robot.fail(
            f"joint '{j.name}' is {j.type}: only revolute, continuous and prismatic joints move an arm; "
            f"lock it with --lock {j.name}=0 or start the chain below it with --base"
        )
    if j.mimic is not None:
        raise robot.fail(
            f"joint '{j.name}' mimics joint '{j.mimic}': mimic joints are not supported; "
            f"lock it with --lock {j.name}=VALUE"
        )


def _below(robot: UrdfRobot, link: str) -> list[str]:
    out, stack = [], [link]
    while stack:
        name = stack.pop()
        out.append(name)
        stack.extend(robot.joints[j].child for j in reversed(robot.child_joints[name]))
    return out


def _ancestors(robot: UrdfRobot, link: str) -> list[str]:
    """The link and the links above it, up to the root."""
    out = [link]
    while out[-1] in robot.parent_joint:
        out.append(robot.joints[robot.parent_joint[out[-1]]].parent)
    return out


def _single_chain_tip(robot: UrdfRobot, base: str, locks: dict[str, float]) -> str:
    """The child of the last moving joint, when the moving joints below ``base`` form one chain."""
    moving = [
        robot.parent_joint[link]
        for link in _below(robot, base)[1:]
        if _held(robot.joints[robot.parent_joint[link]], locks) is None
    ]
    if not moving:
        raise robot.fail(f"no moving joint below link '{base}'")
    for j in moving:
        _check_supported(robot, robot.joints[j])
    ends = [robot.joints[j].child for j in moving]
    last = max(ends, key=lambda link: len(_ancestors(robot, link)))
    on_path = set(_ancestors(robot, last))
    for j, end in zip(moving, ends):
        if end not in on_path:
            fork = next(link for link in _ancestors(robot, end) if link in on_path)
            other = next(m for m, e in zip(moving, ends) if e in on_path and fork in _ancestors(robot, e)[1:])
            first, second = sorted([j, other], key=moving.index)
            raise robot.fail(
                f"the moving joints '{first}' and '{second}' branch at link '{fork}': "
                "a tree of moving joints; choose its chain with --tip LINK"
            )
    return last


def _path(robot: UrdfRobot, base: str, tip: str) -> list[str]:
    """The joints from ``base`` down to ``tip``."""
    joints, link = [], tip
    while link != base:
        if link not in robot.parent_joint:
            raise robot.fail(f"--tip link '{tip}' is not below --base link '{base}': no chain connects them")
        joints.append(robot.parent_joint[link])
        link = robot.joints[joints[-1]].parent
    return joints[::-1]


def _rigid_body(
    robot: UrdfRobot, start: str, stop: str | None, locks: dict[str, float], tip: str
) -> dict[str, Placement]:
    """Every link held rigidly to ``start`` (not through the next chain joint ``stop``), with its
    placement in ``start``'s frame."""
    frames = {start: Placement.identity()}
    stack = [start]
    while stack:
        link = stack.pop()
        for name in robot.child_joints[link]:
            if name == stop:
                continue
            j = robot.joints[name]
            held = _held(j, locks)
            if held is None:
                raise robot.fail(
                    f"joint '{name}' ({j.type}) below link '{start}' moves but is not on the chain to "
                    f"link '{tip}': lock it with --lock {name}=VALUE or choose another --tip"
                )
            frames[j.child] = frames[link].then(held)
            stack.append(j.child)
    return frames


def _prefix(robot: UrdfRobot, joints: list[str], locks: dict[str, float]) -> Placement:
    """The fixed joints from the base link to the first moving joint, composed."""
    out = Placement.identity()
    for name in joints:
        held = _held(robot.joints[name], locks)
        assert held is not None  # the caller passes the joints before the first moving one
        out = out.then(held)
    return out


def _rpy(placement: Placement, given: tuple[float, float, float]) -> tuple[float, float, float]:
    """The roll, pitch, yaw of a composed rotation; the file's own angles when nothing turned it."""
    if np.array_equal(placement.R, rpy_matrix(given)):
        return tuple(float(v) for v in given)  # type: ignore[return-value]
    return matrix_rpy(placement.R)


def _exact3(v: np.ndarray) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    return tuple(exact(float(x)) for x in v)  # type: ignore[return-value]


def _link(robot: UrdfRobot, j: UrdfJoint, prefix: Placement, frames: dict[str, Placement]) -> Link:
    placement = prefix.then(j.origin)
    body = Body.empty()
    for link, frame in frames.items():
        part = robot.body(link)
        if part is not None:
            body = body + part.moved(frame)
    com, inertia = cleaned(body.com), cleaned(body.inertia)
    keys = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
    lim = j.limits
    return Link(
        name=as_identifier(j.child) or "link",
        joint_origin=_exact3(cleaned(placement.p)),
        joint_rpy=_rpy(placement, j.rpy),
        joint_axis=tuple(float(a) + 0.0 for a in cleaned(j.axis)),  # type: ignore[arg-type]
        mass=exact(body.mass),
        com=_exact3(com),
        inertia={k: exact(float(inertia[rc])) for k, rc in keys.items()},
        joint_type="prismatic" if j.type == "prismatic" else "revolute",
        limits=lim if lim is not None and lim != JointLimits() else None,
        joint_name=as_identifier(j.name),
    )


def _check_moves_inertia(robot: UrdfRobot, moving: list[str], links: list[Link]) -> None:
    """Every joint must move some inertia (H would be singular otherwise): for a revolute joint a
    moment about its axis, for a prismatic one a mass. Tried at a few configurations, so a body that
    is on an axis only in some of them is not taken for a massless one."""
    bodies = [_numeric_body(link) for link in links]
    placements = [
        Placement(rpy_matrix(link.joint_rpy), np.array(link.joint_origin, dtype=float)) for link in links
    ]
    axes = [np.array(link.joint_axis) for link in links]
    rng = np.random.default_rng(0)
    configurations = [np.zeros(len(links))] + [rng.uniform(-np.pi, np.pi, len(links)) for _ in range(2)]
    for i, link in enumerate(links):
        moved = 0.0
        for q in configurations:
            frame, carried = Placement.identity(), bodies[i]
            for k in range(i + 1, len(links)):
                frame = frame.then(placements[k]).then(_motion(links[k], axes[k], q[k]))
                carried = carried + bodies[k].moved(frame)
            slides = link.joint_type == "prismatic"
            moved = max(moved, carried.mass if slides else carried.about_axis(np.zeros(3), axes[i]))
        if moved <= 1e-12:
            what = (
                "no mass (the links it carries are massless)"
                if link.joint_type == "prismatic"
                else "no inertia about its axis (the links it carries are massless or on the axis)"
            )
            raise robot.fail(
                f"joint '{moving[i]}' moves {what}, so H would be singular: "
                "give them an <inertial> or lock the joint"
            )


def _numeric_body(link: Link) -> Body:
    i = {k: float(v) for k, v in link.inertia.items()}
    tensor = np.array([[i["xx"], i["xy"], i["xz"]], [i["xy"], i["yy"], i["yz"]], [i["xz"], i["yz"], i["zz"]]])
    return Body(float(link.mass), np.array(link.com, dtype=float), tensor)


def _motion(link: Link, axis: np.ndarray, q: float) -> Placement:
    if link.joint_type == "prismatic":
        return Placement(np.eye(3), axis * q)
    return Placement(axis_rotation(axis, q), np.zeros(3))
