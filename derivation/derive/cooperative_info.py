"""What model.json records about a cooperative system, and the files its folder keeps."""

from __future__ import annotations

from typing import Any

import sympy as sp

from ..describe.cooperative import CooperativeDescription
from .grasped_object import first_arm_frame
from .system import DESCRIPTION_FILE


def cooperative_metadata(desc, systems, q_nom, followers, grasp_points, q) -> dict[str, Any]:
    obj = desc.obj
    R1, o1 = first_arm_frame(desc)
    arms = []
    for i, (arm, grasp, sys_) in enumerate(zip(desc.arms, desc.grasps, systems)):
        if i == 0:
            follows = "reduced coordinates"
        else:
            follows = "identity" if followers[i - 1].identity else "inverse kinematics"
        arms.append(
            {
                "name": arm.name,
                "system": sys_.name,
                "description": arm.file,
                "n_joints": sys_.n,
                "base_origin": [float(x) for x in arm.origin],
                "base_yaw": float(arm.yaw),
                "grasp": {"type": grasp.kind, "at": [float(x) for x in grasp.at]},
                "q_nominal": [float(x) for x in q_nom[i]],
                "joints": follows,
            }
        )
    mass = desc.numeric(obj.mass)
    meta: dict[str, Any] = {
        "cooperative": {
            "frame": f"base of arm {desc.arms[0].name!r} (the paper's absolute frame)",
            "arms": arms,
            "object": {
                "mass": mass,
                "com": [desc.numeric(x) for x in obj.com],
                "inertia": {k: desc.numeric(vv) for k, vv in obj.inertia.items()},
                "motion": obj.motion,
                "nominal_origin": [float(x) for x in obj.origin],
            },
            "sharing": "equal" if all(f.identity for f in followers) else "minimum-norm",
            "object_mass_parameter": object_mass_parameter(desc),
            "squeeze": "along the contact line from the first arm's grasp point to the second's; "
            "positive compresses the object"
            if len(desc.arms) == 2
            else None,
        },
    }
    if desc.friction_mu is not None:
        # Friction alone carries the weight when the two contacts' friction forces add up to it.
        meta["cooperative"]["friction"] = {
            "mu": desc.friction_mu,
            "squeeze_to_hold_N": mass * desc.gravity / (2 * desc.friction_mu),
        }
    branch = systems[0].extra.get("ik_branch")
    if branch is not None:
        meta["ik_branch"] = branch
    return meta


def object_mass_parameter(desc: CooperativeDescription) -> str | None:
    """The parameter whose polynomial is the object's mass (a payload adds to it), if one is."""
    for name, expr in zip(desc.parameterization.names, desc.parameterization.expressions or []):
        if sp.expand(expr - desc.obj.mass) == 0:
            return name
    return None


def description_files(desc: CooperativeDescription) -> dict[str, str]:
    """The cooperative file as it is, and the arm descriptions it names under the names it uses,
    so that the system's folder derives again on its own."""
    files = {DESCRIPTION_FILE: desc.path.read_text(encoding="utf-8")}
    for arm in desc.arms:
        files[arm.file] = (desc.path.parent / arm.file).read_text(encoding="utf-8")
    return files
