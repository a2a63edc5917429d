"""An arm's URDF compiled by MuJoCo's own URDF importer into the plain rigid-body plant the URDF
describes: the links' kinematics and inertials, nothing else.

What the importer would otherwise add, and what is done about it:

- geometry: ``<visual>`` and ``<collision>`` are removed from the text before MuJoCo reads it (so no
  mesh file is needed), and contacts are disabled;
- ``<dynamics damping friction>`` becomes joint damping and frictionloss, ``<limit lower upper>`` a
  joint range (a limit constraint), ``<limit effort>`` a clamp of the actuator force: all are reset
  (damping, frictionloss, armature, stiffness 0; no range, no force clamp), since Pinocchio's
  dynamics (crba, rnea, aba) use none of them;
- ``<mimic>`` becomes a joint equality constraint (MuJoCo 4.1 does so): removed, so that every
  joint is independent, as in Pinocchio's buildModelFromUrdf (mimic=False, its default);
- static bodies are kept as bodies (``fusestatic="false"``) so that every link, e.g. a tool frame,
  can be named; inertias are used as written (``balanceinertia="false"``,
  ``inertiafromgeom="false"``, no mass or inertia bounds).

Locked joints (``locks={"panda_finger_joint1": 0.02, ...}``) are removed and their child body is
fixed at the joint's value: a hinge turns the child's frame about the axis, a slide moves it along
the axis. The child stays a separate massive body on its parent, the mechanism of Pinocchio's
buildReducedModel with the same values.

Every remaining hinge or slide joint gets a motor actuator of the same name (gain 1, unlimited
control and force): ``data.ctrl`` is the joint torque, held by RK4 over all four stages of a step.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import mujoco

MOVING_TYPES = ("revolute", "continuous", "prismatic")

# The importer reads the compiler element of a <mujoco> extension inside <robot>.
COMPILER = {
    "fusestatic": "false",
    "discardvisual": "true",
    "balanceinertia": "false",
    "inertiafromgeom": "false",
    "boundmass": "0",
    "boundinertia": "0",
    "angle": "radian",
}


def import_mujoco() -> Any:
    """The ``mujoco`` module, or an ImportError that says how to get it."""
    try:
        import mujoco
    except ImportError as exc:
        raise ImportError("coopgen.plants needs the optional package 'mujoco' (pip install mujoco)") from exc
    return mujoco


def plain_urdf(urdf_path: str | Path) -> tuple[str, dict[str, str]]:
    """The URDF's text with only links (their inertials) and joints (without mimic), plus the
    compiler settings above; and the type of every joint by name."""
    path = Path(urdf_path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ValueError(f"{path}: not a readable URDF file ({exc})") from None
    if root.tag != "robot":
        raise ValueError(f"{path}: root element: expected 'robot', got {root.tag!r}")
    types: dict[str, str] = {}
    for child in list(root):
        if child.tag == "link":
            for part in [e for e in child if e.tag != "inertial"]:
                child.remove(part)
        elif child.tag == "joint":
            for part in child.findall("mimic"):
                child.remove(part)
            types[child.get("name", "")] = child.get("type", "")
        else:  # materials, transmissions, gazebo, and any mujoco extension of the file's own
            root.remove(child)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", COMPILER)
    return ET.tostring(root, encoding="unicode"), types


def checked_locks(path: Path, locks: Mapping[str, float] | None, types: dict[str, str]) -> dict[str, float]:
    """``locks`` as {joint name: finite value}, every name a moving joint of the URDF."""
    out: dict[str, float] = {}
    for name, value in (locks or {}).items():
        if types.get(name) not in MOVING_TYPES:
            moving = [n for n, t in types.items() if t in MOVING_TYPES]
            raise ValueError(f"{path}: locks: {name!r} is not a moving joint (moving joints: {moving})")
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not math.isfinite(number):
            raise ValueError(f"{path}: locks[{name!r}]: expected a finite number, got {value!r}")
        out[name] = number
    return out


def lock_joint(spec: mujoco.MjSpec, name: str, value: float) -> None:
    """Remove joint ``name`` and fix its child body where the joint at ``value`` would put it. The
    importer puts a URDF joint at its child body's origin, so a hinge only turns the frame."""
    mujoco = import_mujoco()
    joint = spec.joint(name)
    body = joint.parent
    axis = np.asarray(joint.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    if np.any(joint.pos):
        raise ValueError(f"locks: joint {name!r} is not at its body's origin")
    pos, quat = np.array(body.pos, dtype=float), np.array(body.quat, dtype=float)
    quat /= np.linalg.norm(quat)
    frame = np.empty(9)
    mujoco.mju_quat2Mat(frame, quat)
    frame = frame.reshape(3, 3)
    if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
        turn, turned = np.empty(4), np.empty(4)
        mujoco.mju_axisAngle2Quat(turn, axis, value)
        mujoco.mju_mulQuat(turned, quat, turn)
        body.quat = turned
    elif joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = pos + frame @ (axis * value)
    else:
        raise ValueError(f"locks: joint {name!r} is neither a hinge nor a slide")
    spec.delete(joint)


def make_ideal(joint: Any, mujoco: Any) -> None:
    """No damping, friction, armature, spring, range or force clamp: the URDF's rigid bodies only."""
    joint.damping = np.zeros_like(joint.damping)  # MuJoCo 4: polynomial coefficients
    joint.stiffness = np.zeros_like(joint.stiffness)
    joint.frictionloss = 0.0
    joint.armature = 0.0
    joint.margin = 0.0
    joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE


def add_motor(spec: mujoco.MjSpec, joint_name: str, mujoco: Any) -> None:
    """A motor of gain 1 on ``joint_name``, named after it, with unlimited control and force."""
    act = spec.add_actuator(name=joint_name, target=joint_name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_motor()
    act.damping = np.zeros_like(act.damping)
    act.armature = 0.0
    act.gear = [1.0, 0, 0, 0, 0, 0]
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE


def set_plant_options(spec: mujoco.MjSpec, dt: float, gravity: Sequence[float]) -> None:
    """RK4 at ``dt``, the given gravity, no contacts, and no silent reset on divergence (a
    diverged run shows as non-finite state)."""
    mujoco = import_mujoco()
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: expected a positive time step, got {dt!r}")
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ValueError(f"gravity: expected 3 finite numbers, got {gravity!r}")
    opt = spec.option
    opt.timestep = float(dt)
    opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    opt.gravity = g
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_AUTORESET


def arm_spec_from_urdf(
    urdf_path: str | Path,
    locks: Mapping[str, float] | None = None,
    *,
    dt: float = 1e-3,
    gravity: Sequence[float] = (0.0, 0.0, -9.81),
) -> mujoco.MjSpec:
    """The MjSpec of the URDF's arm as described in the module docstring (uncompiled, to edit or
    attach into a larger scene)."""
    mujoco = import_mujoco()
    path = Path(urdf_path)
    text, types = plain_urdf(path)
    fixed = checked_locks(path, locks, types)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as exc:
        raise ValueError(f"{path}: MuJoCo's URDF import failed: {exc}") from None
    for name, value in fixed.items():
        lock_joint(spec, name, value)
    moving = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
    for joint in spec.joints:
        make_ideal(joint, mujoco)
        if joint.type in moving:
            add_motor(spec, joint.name, mujoco)
    set_plant_options(spec, dt, gravity)
    return spec


def mujoco_model_from_urdf(
    urdf_path: str | Path,
    locks: Mapping[str, float] | None = None,
    *,
    dt: float = 1e-3,
    gravity: Sequence[float] = (0.0, 0.0, -9.81),
) -> mujoco.MjModel:
    """The compiled MjModel of :func:`arm_spec_from_urdf`."""
    return arm_spec_from_urdf(urdf_path, locks, dt=dt, gravity=gravity).compile()


def mjcf_from_urdf(
    urdf_path: str | Path,
    locks: Mapping[str, float] | None = None,
    *,
    dt: float = 1e-3,
    gravity: Sequence[float] = (0.0, 0.0, -9.81),
) -> str:
    """The same model as MJCF text (for a C program that loads it with mj_loadXML)."""
    spec = arm_spec_from_urdf(urdf_path, locks, dt=dt, gravity=gravity)
    spec.compile()
    return spec.to_xml()


def moving_joint_names(model: mujoco.MjModel) -> list[str]:
    """Names of the model's hinge and slide joints, in the order of their qpos (and dof) slots."""
    mujoco = import_mujoco()
    moving = {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)}
    joints = [j for j in range(model.njnt) if int(model.jnt_type[j]) in moving]
    return [model.joint(j).name for j in sorted(joints, key=lambda j: model.jnt_qposadr[j])]
