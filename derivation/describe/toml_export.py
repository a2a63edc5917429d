"""An arm description written as the TOML that ``arm.py`` reads: the place to add parameter sets and
named quantities to an imported robot.

Numbers are written as the shortest decimal that reads back to the same float, and the reader
enters a decimal exactly, so the file derives to the same system as the description it came from.
Names are written as TOML strings everywhere, comments included, so no name can break out of its
line.
"""

from __future__ import annotations

import sympy as sp

from .arm import ArmDescription, JointLimits, Link
from .fields import INERTIA_KEYS
from .rotations import exact
from .urdf import UrdfArm


def description_to_toml(desc: ArmDescription, annotate: bool = True) -> str:
    """The TOML text of ``desc`` (comments give units and frames, and the URDF it came from).
    ``annotate=False``: without the comments about a URDF source, so that the text of an imported
    URDF and of the TOML written from it are the same (the normalised copy a system keeps)."""
    urdf = isinstance(desc, UrdfArm) and annotate
    out = _header(desc, urdf)
    out += ["kind = " + _string("arm"), "name = " + _string(desc.name), "title = " + _string(desc.title)]
    out += [f"gravity = {_number(desc.gravity)}  # m/s^2, along -z of the base frame", ""]
    if desc.quantities:
        out += ["[quantities]"]
        out += [f"{_key(str(s))} = {_number(v)}" for s, v in desc.quantities.items()] + [""]
    for i, link in enumerate(desc.links):
        out += _link(desc, i, link, urdf)
    out += _tool(desc)
    if desc.ik_branch is not None:
        joint, sign = desc.ik_branch
        out += ["[ik]", f"branch_joint = {_string(desc.links[joint].name)}", f"branch_sign = {sign}", ""]
    out += _parameters(desc)
    return "\n".join(out).rstrip("\n") + "\n"


def _header(desc: ArmDescription, urdf: bool) -> list[str]:
    out = []
    if urdf:
        assert isinstance(desc, UrdfArm)
        out += [
            f"# Imported from the URDF file {_string(desc.path.name)} (sha256 {desc.sha256}),",
            f"# the chain from link {_string(desc.base_link)} to link {_string(desc.tip_link)}.",
        ]
        if desc.locks:
            locked = ", ".join(f"{_string(j)} = {_number(v)}" for j, v in desc.locks.items())
            out += [f"# Locked joints (rad or m), merged as fixed: {locked}."]
    out += [
        "# Units: m, kg, kg m^2, rad; a prismatic joint's q is in m. Each [[links]] entry is the body",
        "# one joint moves, in that joint's frame: joint.origin and joint.rpy (URDF roll, pitch, yaw)",
        "# place it in the previous link's frame (the base frame for the first); the joint turns about",
        "# or slides along joint.axis, given in its own frame. com and inertia (about the centre of",
        "# mass, in the link's axes) are the link's.",
    ]
    return out + [""]


def _link(desc: ArmDescription, i: int, link: Link, urdf: bool) -> list[str]:
    out = ["[[links]]"]
    if urdf:
        assert isinstance(desc, UrdfArm)
        out += [
            f"# URDF joint {_string(desc.joint_names[i])} ({link.joint_type}) moves link {_string(link.name)}"
        ]
        others = desc.merged[i][1:]
        if others:
            out += ["# with the links fixed to it: " + ", ".join(_string(n) for n in others)]
    unit = "kg m^2 about the centre of mass, link axes"
    inertia = ", ".join(f"{k} = {_value(link.inertia[k])}" for k in INERTIA_KEYS)
    out += [
        f"name = {_string(link.name)}",
        f"mass = {_value(link.mass)}  # kg",
        f"com = {_vector(link.com)}  # m, in the link frame",
        f"inertia = {{ {inertia} }}  # {unit}",
        "[links.joint]",
        *([f"name = {_string(link.joint_name)}"] if link.joint_name else []),
        f"type = {_string(link.joint_type)}",
        f"origin = {_vector(link.joint_origin)}  # m, in the previous link's frame",
        f"rpy = {_vector(link.joint_rpy)}  # rad",
        f"axis = {_vector(link.joint_axis)}  # unit, in the joint frame",
    ]
    if link.limits is not None and link.limits != JointLimits():
        out += [f"limits = {_limits(link)}"]
    return out + [""]


def _limits(link: Link) -> str:
    lim = link.limits
    assert lim is not None
    units = {"revolute": ("rad", "rad/s", "N m"), "prismatic": ("m", "m/s", "N")}[link.joint_type]
    fields = [(k, getattr(lim, k)) for k in ("lower", "upper", "velocity", "effort")]
    text = ", ".join(f"{k} = {_number(v)}" for k, v in fields if v is not None)
    return f"{{ {text} }}  # {units[0]}, {units[1]}, {units[2]}"


def _tool(desc: ArmDescription) -> list[str]:
    where = desc.links[desc.tool_link].name
    out = ["[tool]"]
    if isinstance(desc, UrdfArm):
        out += [f"# The frame of link {_string(desc.tip_link)}, in the frame of link {_string(where)}."]
    return out + [
        f"link = {_string(where)}",
        f"point = {_vector(desc.tool_point)}  # m, the tool frame's origin in the link frame",
        f"rpy = {_vector(desc.tool_rpy)}  # rad, the tool frame's orientation in the link frame",
        "",
    ]


def _parameters(desc: ArmDescription) -> list[str]:
    param = desc.parameterization
    out = []
    if param.expressions is None:
        out += [
            "# The parameters are the standard ten per link, in Pinocchio's order:",
            "# m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz (m_1 ... Izz_n), first moments and inertias",
            "# about the link frame's origin; this file's values are the set 'nominal'. Named quantities",
            "# ([quantities]) and further parameter sets ([param_sets]) can be added here.",
        ]
    else:
        out += ["[parameters]", "names = [" + ", ".join(_string(n) for n in param.names) + "]"]
        out += ["[parameters.expressions]"]
        out += [f"{_key(n)} = {_string(str(e))}" for n, e in zip(param.names, param.expressions)]
        out += [""]
    if desc.param_sets:
        out += ["[param_sets]"]
        out += [f"{_key(k)} = [" + ", ".join(_number(x) for x in v) + "]" for k, v in desc.param_sets.items()]
    return out


def _number(x: float | sp.Expr) -> str:
    return repr(float(x) + 0.0)  # + 0.0: no -0.0


def _value(e: sp.Expr | float) -> str:
    """A number as a decimal when that is exact, otherwise the expression as a string."""
    if isinstance(e, (int, float)):
        return _number(e)
    e = e if isinstance(e, sp.Basic) else sp.Float(e)  # never a string: no parsing here
    if e.is_number and exact(float(e)) == e:
        return _number(e)
    return _string(str(e))


def _vector(v) -> str:
    return "[" + ", ".join(_value(x) for x in v) + "]"


def _string(s: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _key(k: str) -> str:
    bare = k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k)
    return k if bare else _string(k)
