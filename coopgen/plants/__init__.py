"""Independent plants for closed-loop checks: MuJoCo models of an arm (or a two-arm cell) built by
MuJoCo's own URDF compiler from the same URDF the rest of the tool chain reads.

MuJoCo is optional: importing this package does not import it; the first function that needs it
raises an ImportError naming the package to install.
"""

from .mujoco_cell import BoxBody, TwoArmCell, two_arm_cell, two_arm_cell_mjcf, weld_residual, weld_wrench
from .mujoco_ik import solve_site_pose
from .mujoco_plant import MujocoPlant, PlantLog, save_model
from .mujoco_urdf import arm_spec_from_urdf, mjcf_from_urdf, moving_joint_names, mujoco_model_from_urdf

__all__ = [
    "BoxBody",
    "MujocoPlant",
    "PlantLog",
    "TwoArmCell",
    "arm_spec_from_urdf",
    "mjcf_from_urdf",
    "moving_joint_names",
    "mujoco_model_from_urdf",
    "solve_site_pose",
    "save_model",
    "two_arm_cell",
    "two_arm_cell_mjcf",
    "weld_residual",
    "weld_wrench",
]
