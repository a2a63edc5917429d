"""Pinocchio models for the tests and benchmarks to compare the derivation with: an arm's
description rebuilt in Pinocchio (the independent engine), and Pinocchio's own model of a URDF.

For a description only the parsed geometry is used: each joint is placed at its origin, turned by
its rpy (URDF order, as Pinocchio's rpyToMatrix), and turns about (or slides along) its axis; each
body carries its mass, CoM and inertia about the CoM. Pinocchio is a test dependency, imported only
here.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from coopgen_derive.describe.arm import ArmDescription, load_arm


def pinocchio_model(path: str | Path) -> tuple[Any, Any]:
    """(pinocchio.Model, pinocchio.Data) of the arm described in ``path``."""
    return description_model(load_arm(path))


def description_model(desc: ArmDescription) -> tuple[Any, Any]:
    """(pinocchio.Model, pinocchio.Data) rebuilt from a parsed description."""
    import pinocchio as pin

    model = pin.Model()
    parent = 0
    for link in desc.links:
        origin = np.array([desc.numeric(x) for x in link.joint_origin])
        placement = pin.SE3(pin.rpy.rpyToMatrix(*link.joint_rpy), origin)
        axis = np.array(link.joint_axis)
        if link.joint_type == "prismatic":
            joint = pin.JointModelPrismaticUnaligned(axis)
        else:
            joint = pin.JointModelRevoluteUnaligned(axis)
        jid = model.addJoint(parent, joint, placement, link.name)
        i = {k: desc.numeric(v) for k, v in link.inertia.items()}
        inertia = np.array(
            [[i["xx"], i["xy"], i["xz"]], [i["xy"], i["yy"], i["yz"]], [i["xz"], i["yz"], i["zz"]]]
        )
        com = np.array([desc.numeric(x) for x in link.com])
        model.appendBodyToJoint(jid, pin.Inertia(desc.numeric(link.mass), com, inertia), pin.SE3.Identity())
        parent = jid
    model.gravity = pin.Motion(np.array([0.0, 0.0, -desc.gravity, 0.0, 0.0, 0.0]))
    return model, model.createData()


def urdf_model(path: str | Path, locks: Mapping[str, float] | None = None) -> tuple[Any, Any]:
    """Pinocchio's model of a URDF file (pin.buildModelFromUrdf), with the ``locks`` joints frozen at
    their values (pin.buildReducedModel)."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(path))
    if locks:
        q0 = pin.neutral(model)
        ids = []
        for name, value in locks.items():
            jid = model.getJointId(name)
            at = model.joints[jid].idx_q
            if model.joints[jid].nq == 2:  # a continuous joint: (cos, sin) of its angle
                q0[at : at + 2] = [np.cos(value), np.sin(value)]
            else:
                q0[at] = value
            ids.append(jid)
        model = pin.buildReducedModel(model, ids, q0)
    return model, model.createData()


def configuration(model: Any, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration vector for joint angles and displacements ``q``: a continuous
    joint's angle enters as (cos, sin)."""
    out: list[float] = []
    for j in range(1, model.njoints):
        x = float(q[model.joints[j].idx_v])
        out += [np.cos(x), np.sin(x)] if model.joints[j].nq == 2 else [x]
    return np.array(out)
