"""The MJCF of an arm description, for the benchmark's MuJoCo-stepped loop: the same geometry the
derivation reads (joint placements, URDF-order rpy, axes, masses, CoMs, inertias about the CoM),
one motor per joint, RK4 at the given step, no contacts, no geometry.

MuJoCo refuses a moving body whose principal inertia is below mjMINVAL (1e-15), and a slender rod
has none about its own axis; such an entry is raised to ``ROD_INERTIA``, which moves no joint's
torque of an arm whose rods turn only about axes normal to them (checked against the model before
the benchmark times anything)."""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

from coopgen_derive.describe.arm import load_arm

ROD_INERTIA = 1e-12  # kg m^2


def _numbers(values: list[float]) -> str:
    return " ".join(repr(float(v)) for v in values)


def arm_mjcf(path: Path, dt: float) -> str:
    """MJCF text of the arm described in ``path``, stepped by RK4 at ``dt``."""
    desc = load_arm(path)
    lines = []
    for k, link in enumerate(desc.links):
        origin = [desc.numeric(x) for x in link.joint_origin]
        i = {key: desc.numeric(v) for key, v in link.inertia.items()}
        diag = [max(i["xx"], ROD_INERTIA), max(i["yy"], ROD_INERTIA), max(i["zz"], ROD_INERTIA)]
        full = diag + [i["xy"], i["xz"], i["yz"]]
        kind = "slide" if link.joint_type == "prismatic" else "hinge"
        com = [desc.numeric(x) for x in link.com]
        lines += [
            "  " * (k + 2) + f'<body name={quoteattr(link.name)} pos="{_numbers(origin)}" '
            f'euler="{_numbers(link.joint_rpy)}">',
            "  " * (k + 3)
            + f'<joint name={quoteattr(link.name)} type="{kind}" axis="{_numbers(link.joint_axis)}"/>',
            "  " * (k + 3) + f'<inertial pos="{_numbers(com)}" mass="{float(desc.numeric(link.mass))!r}" '
            f'fullinertia="{_numbers(full)}"/>',
        ]
    lines += ["  " * (k + 2) + "</body>" for k in reversed(range(len(desc.links)))]
    motors = [
        f'    <motor name={quoteattr(link.name)} joint={quoteattr(link.name)} gear="1"/>'
        for link in desc.links
    ]
    return "\n".join(
        [
            f"<mujoco model={quoteattr(desc.name)}>",
            '  <compiler angle="radian" eulerseq="XYZ" boundmass="0" boundinertia="0"/>',
            f'  <option timestep="{dt!r}" integrator="RK4" gravity="0 0 {-desc.gravity!r}">',
            '    <flag contact="disable"/>',
            "  </option>",
            "  <worldbody>",
            *lines,
            "  </worldbody>",
            "  <actuator>",
            *motors,
            "  </actuator>",
            "</mujoco>",
        ]
    )
