"""URDF files for the tests: the robots of example-robot-data (located in the installed package,
never copied), a 4-joint arm written here with every feature the importer merges, and a small
builder for the files the importer must reject."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path


def example_robot(relative: str) -> Path:
    """A URDF of the installed example-robot-data package, e.g. 'ur_description/urdf/ur5_robot.urdf'."""
    dist = importlib.metadata.distribution("example-robot-data")
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))) / relative
    if not path.is_file():
        raise FileNotFoundError(f"example-robot-data {dist.version} has no {relative} (looked in {path})")
    return path


UR5 = "ur_description/urdf/ur5_robot.urdf"
PANDA = "panda_description/urdf/panda.urdf"
PANDA_LOCKS = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}


def inertial(
    mass: float, xyz: str = "0 0 0", rpy: str = "0 0 0", diag: str = "0.01 0.02 0.025", off="0 0 0"
) -> str:
    ixx, iyy, izz = diag.split()
    ixy, ixz, iyz = off.split()
    return (
        f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy}" ixz="{ixz}" iyz="{iyz}"/></inertial>'
    )


def link(name: str, body: str = "") -> str:
    return f'<link name="{name}">{body}</link>'


def joint(
    name: str, kind: str, parent: str, child: str, xyz="0 0 0.1", rpy="0 0 0", axis="0 0 1", extra=""
) -> str:
    limit = (
        '<limit lower="-1" upper="1" effort="10" velocity="1"/>' if kind in ("revolute", "prismatic") else ""
    )
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def robot(*parts: str, name: str = "test_arm") -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(parts) + "\n</robot>\n"


def two_joint_arm(*extra: str) -> list[str]:
    """base -> j1 (revolute z) -> l1 -> j2 (revolute y) -> l2, both links with mass."""
    return [
        link("base"),
        link("l1", inertial(1.0, "0 0 0.1")),
        link("l2", inertial(0.5, "0.1 0 0")),
        joint("j1", "revolute", "base", "l1"),
        joint("j2", "revolute", "l1", "l2", xyz="0 0 0.2", axis="0 1 0"),
        *extra,
    ]


# A 4-joint arm with what an importer must get right: fixed frames with turns above the first
# joint (on a base link with a mass the arm never moves), a prismatic first joint on an axis along
# no frame axis, a non-unit revolute axis, a massless link fixed to a massive one between two moving
# joints, a continuous joint, turned inertial frames everywhere, a fixed sensor branch, a finger on
# a prismatic joint (locked), a joint axis -x and a tool flange without an inertial.
SLIDER_ARM = """<?xml version="1.0"?>
<robot name="slider_arm">
  <link name="world"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="0.1 -0.2 0.05" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="base_link">
    <inertial><mass value="5.0"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="pedestal_joint" type="fixed">
    <parent link="base_link"/><child link="pedestal"/>
    <origin xyz="0 0 0.2" rpy="0.2 -0.1 0"/>
  </joint>
  <link name="pedestal"/>
  <joint name="slide" type="prismatic">
    <parent link="pedestal"/><child link="carriage"/>
    <origin xyz="0 0 0.3" rpy="0 0 0.4"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-0.5" upper="0.5" effort="200" velocity="1.0"/>
  </joint>
  <link name="carriage">
    <inertial>
      <origin xyz="0.01 0.02 -0.03" rpy="0.3 -0.2 0.7"/>
      <mass value="3.0"/>
      <inertia ixx="0.03" iyy="0.04" izz="0.05" ixy="0.001" ixz="-0.002" iyz="0.003"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="carriage"/><child link="upper"/>
    <origin xyz="0.05 0 0.1" rpy="0 0 0"/>
    <axis xyz="1 2 2"/>
    <limit lower="-2" upper="2" effort="80" velocity="2.0"/>
  </joint>
  <link name="upper"/>
  <joint name="upper_shell_joint" type="fixed">
    <parent link="upper"/><child link="upper_shell"/>
    <origin xyz="0.2 0 0.05" rpy="0 0.5 0"/>
  </joint>
  <link name="upper_shell">
    <inertial>
      <origin xyz="0.1 0.01 0" rpy="0 0 0.25"/>
      <mass value="2.0"/>
      <inertia ixx="0.004" iyy="0.02" izz="0.021" ixy="0" ixz="0.0005" iyz="0"/>
    </inertial>
  </link>
  <joint name="elbow" type="continuous">
    <parent link="upper_shell"/><child link="fore"/>
    <origin xyz="0.3 0.02 0" rpy="1.5707963267948966 0 -0.3"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" velocity="3.0"/>
  </joint>
  <link name="fore">
    <inertial>
      <origin xyz="0.12 0 0.01" rpy="0.1 0.2 0.3"/>
      <mass value="1.2"/>
      <inertia ixx="0.002" iyy="0.01" izz="0.011" ixy="0.0001" ixz="0" iyz="0.0002"/>
    </inertial>
  </link>
  <joint name="fore_sensor_joint" type="fixed">
    <parent link="fore"/><child link="sensor"/>
    <origin xyz="0.05 0.03 0.02" rpy="0.4 0 0"/>
  </joint>
  <link name="sensor">
    <inertial>
      <mass value="0.2"/><inertia ixx="0.0001" iyy="0.0001" izz="0.00015" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="finger" type="prismatic">
    <parent link="fore"/><child link="finger_link"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
  </joint>
  <link name="finger_link">
    <inertial>
      <origin xyz="0 0.01 0"/><mass value="0.05"/>
      <inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="fore"/><child link="hand"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="4.0"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.03 0.0 0.01" rpy="0 0.3 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0004" iyy="0.0005" izz="0.0006" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="hand"/><child link="flange"/>
    <origin xyz="0.05 0.01 0" rpy="0.1 0.2 0.3"/>
  </joint>
  <link name="flange"/>
</robot>
"""
SLIDER_TIP = "flange"
SLIDER_LOCKS = {"finger": 0.01}
