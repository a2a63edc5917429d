"""Real arms for the tests: UR5 and Panda from example-robot-data, read by Pinocchio's own URDF
parser, and their ArmDescription built from Pinocchio's model (joint placements, joint axes,
inertias), so the derivation and Pinocchio start from the same numbers.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from coopgen_derive.describe.arm import ArmDescription, Link
from coopgen_derive.describe.fields import Parameterization
from coopgen_derive.describe.rotations import exact

STANDARD = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def example_robot(relative: str) -> Path:
    """A file of the installed example-robot-data package (``ur_description/urdf/ur5_robot.urdf``)."""
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or []:
        if str(f).endswith("robots/" + relative):
            return Path(str(f.locate()))
    raise FileNotFoundError(f"example-robot-data has no robots/{relative}")


def joint_kind_axis(jm: Any) -> tuple[str, tuple[float, float, float]]:
    short = jm.shortname()
    if short in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return "revolute", AXES[short[-1]]
    if short in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "prismatic", AXES[short[-1]]
    if short == "JointModelRevoluteUnaligned":
        return "revolute", tuple(float(x) for x in jm.extract().axis)
    if short == "JointModelPrismaticUnaligned":
        return "prismatic", tuple(float(x) for x in jm.extract().axis)
    raise ValueError(f"joint type {short} is not a one-DoF joint of a chain")


def arm_from_pinocchio(model: Any, name: str, tool_frame: str, path: Path) -> ArmDescription:
    """The chain of a Pinocchio model (one DoF per joint, each joint the child of the previous)."""
    import pinocchio as pin

    links = []
    for j in range(1, model.njoints):
        if model.parents[j] != j - 1:
            raise ValueError(f"{name}: joint {j} is not a child of joint {j - 1}")
        kind, axis = joint_kind_axis(model.joints[j])
        placement = model.jointPlacements[j]
        inertia = model.inertias[j]
        inertia_c = inertia.inertia  # about the CoM, in the joint frame
        links.append(
            Link(
                name=model.names[j],
                joint_origin=tuple(exact(x) for x in placement.translation),
                joint_rpy=tuple(float(x) for x in pin.rpy.matrixToRpy(placement.rotation)),
                joint_axis=axis,
                mass=exact(inertia.mass),
                com=tuple(exact(x) for x in inertia.lever),
                inertia={
                    "xx": exact(inertia_c[0, 0]),
                    "yy": exact(inertia_c[1, 1]),
                    "zz": exact(inertia_c[2, 2]),
                    "xy": exact(inertia_c[0, 1]),
                    "xz": exact(inertia_c[0, 2]),
                    "yz": exact(inertia_c[1, 2]),
                },
                joint_type=kind,
            )
        )
    frame = model.frames[model.getFrameId(tool_frame)]
    names = [f"{p}_{i + 1}" for i in range(len(links)) for p in STANDARD]
    return ArmDescription(
        path=path,
        name=name,
        title=name,
        gravity=float(-model.gravity.linear[2]),
        quantities={},
        links=links,
        tool_link=int(frame.parentJoint) - 1,
        tool_point=tuple(exact(x) for x in frame.placement.translation),
        parameterization=Parameterization(names=names, expressions=None),
        tool_rpy=tuple(float(x) for x in pin.rpy.matrixToRpy(frame.placement.rotation)),
    )


@dataclass
class Robot:
    desc: ArmDescription
    model: Any  # pinocchio.Model
    data: Any
    frame: int  # the tool frame's id


def ur5() -> Robot:
    import pinocchio as pin

    path = example_robot("ur_description/urdf/ur5_robot.urdf")
    model = pin.buildModelFromUrdf(str(path))
    desc = arm_from_pinocchio(model, "ur5", "tool0", path)
    return Robot(desc, model, model.createData(), model.getFrameId("tool0"))


def panda() -> Robot:
    """The Panda arm with its two finger joints locked at 0 (their bodies join the last link)."""
    import pinocchio as pin

    path = example_robot("panda_description/urdf/panda.urdf")
    full = pin.buildModelFromUrdf(str(path))
    fingers = [full.getJointId(f"panda_finger_joint{k}") for k in (1, 2)]
    model = pin.buildReducedModel(full, fingers, np.zeros(full.nq))
    desc = arm_from_pinocchio(model, "panda", "panda_hand_tcp", path)
    return Robot(desc, model, model.createData(), model.getFrameId("panda_hand_tcp"))


def standard_parameters(model: Any) -> np.ndarray:
    """Pinocchio's dynamic parameters of every body, in its order (m, mc, I about the joint)."""
    return np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])


# A chain with a prismatic joint along no frame axis, revolute joints about skew axes, joint frames
# turned by general roll-pitch-yaw angles and the tool on an intermediate link (index 2).
MIXED = [  # type, origin, rpy, axis, mass, com, inertia about the CoM (xx, yy, zz, xy, xz, yz)
    ("revolute", (0, 0, 0.1), (0, 0, 0), (0, 0, 1),
     3.0, (0.02, -0.01, 0.1), (0.05, 0.04, 0.02, 0.001, -0.002, 0.0005)),
    ("prismatic", (0.05, 0.02, 0.3), (0.2, -0.3, 0.1), (0.6, 0, 0.8),
     1.5, (0.1, 0.02, -0.03), (0.01, 0.02, 0.015, 0.001, 0, -0.001)),
    ("revolute", (0.3, 0, 0.05), (0, 0.5, -0.4), (0.36, 0.48, 0.8),
     1.0, (0.12, 0.01, 0.02), (0.004, 0.01, 0.009, -0.0005, 0.0003, 0.0002)),
    ("revolute", (0.2, 0.01, 0), (0.3, 0, 0), (0, 1, 0),
     0.6, (0.05, 0, 0.01), (0.002, 0.003, 0.0025, 0, 0.0001, 0)),
]  # fmt: skip
MIXED_TOOL = (2, (0.1, 0.05, 0.02), (0.1, 0.2, 0.3))


def mixed_chain() -> Robot:
    """MIXED as an ArmDescription and, built joint by joint, as a Pinocchio model (unaligned
    prismatic and revolute joints), with the tool as an operational frame."""
    import pinocchio as pin

    model = pin.Model()
    links = []
    for k, (kind, origin, rpy, axis, mass, com, (xx, yy, zz, xy, xz, yz)) in enumerate(MIXED):
        joint = pin.JointModelRevoluteUnaligned if kind == "revolute" else pin.JointModelPrismaticUnaligned
        placement = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(origin, dtype=float))
        jid = model.addJoint(k, joint(np.array(axis, dtype=float)), placement, f"j{k}")
        tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        body = pin.Inertia(mass, np.array(com, dtype=float), tensor)
        model.appendBodyToJoint(jid, body, pin.SE3.Identity())
        links.append(
            Link(
                name=f"j{k}",
                joint_origin=tuple(exact(x) for x in origin),
                joint_rpy=tuple(float(x) for x in rpy),
                joint_axis=tuple(float(x) for x in axis),
                mass=exact(mass),
                com=tuple(exact(x) for x in com),
                inertia={
                    n: exact(x)
                    for n, x in zip(("xx", "yy", "zz", "xy", "xz", "yz"), (xx, yy, zz, xy, xz, yz))
                },
                joint_type=kind,
            )
        )
    link, point, rpy = MIXED_TOOL
    tool = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(point, dtype=float))
    frame = model.addFrame(pin.Frame("tool", link + 1, 0, tool, pin.FrameType.OP_FRAME))
    names = [f"{p}_{i + 1}" for i in range(len(links)) for p in STANDARD]
    desc = ArmDescription(
        path=Path("mixed-chain"),
        name="mixed-chain",
        title="mixed chain",
        gravity=9.81,
        quantities={},
        links=links,
        tool_link=link,
        tool_point=tuple(exact(x) for x in point),
        parameterization=Parameterization(names=names, expressions=None),
        tool_rpy=rpy,
    )
    return Robot(desc, model, model.createData(), frame)
