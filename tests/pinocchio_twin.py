"""An arm's description rebuilt in Pinocchio: the independent engine the tests and benchmarks
compare the derivation with.

Only the parsed geometry is used: each joint is placed at its origin, turned by its rpy (URDF
order, as Pinocchio's rpyToMatrix), and turns about its axis; each body carries its mass, CoM and
inertia about the CoM. Pinocchio is a test dependency, imported only here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from coopgen_derive.describe.arm import load_arm


def pinocchio_model(path: str | Path) -> tuple[Any, Any]:
    """(pinocchio.Model, pinocchio.Data) of the arm described in ``path``."""
    import pinocchio as pin

    desc = load_arm(path)
    model = pin.Model()
    parent = 0
    for link in desc.links:
        origin = np.array([desc.numeric(x) for x in link.joint_origin])
        placement = pin.SE3(pin.rpy.rpyToMatrix(*link.joint_rpy), origin)
        joint = pin.JointModelRevoluteUnaligned(np.array(link.joint_axis))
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
