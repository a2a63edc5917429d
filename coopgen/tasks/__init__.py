"""Tasks: joint waypoints, tool paths (positions, poses), the time law, and the joint reference
planned from them (inverse kinematics for a 3-joint arm's point path, the damped CLIK planner for
any arm and any pose path), checked against the joint limits."""

from __future__ import annotations

from .joint_paths import JointPath, joint_path_reference
from .limits import JointLimitError, check_joint_limits
from .paths import LinePath, QuinticTimeLaw, SemicirclePath, ToolPath, WaypointPath
from .planner import PlannerOptions, TaskReference, plan_reference
from .pose import PosePath, TaskSamples
from .reference import JointReference, TrajectoryError, joint_line_reference, joint_reference

__all__ = [
    "JointLimitError",
    "JointPath",
    "JointReference",
    "LinePath",
    "PlannerOptions",
    "PosePath",
    "QuinticTimeLaw",
    "SemicirclePath",
    "TaskReference",
    "TaskSamples",
    "ToolPath",
    "TrajectoryError",
    "WaypointPath",
    "check_joint_limits",
    "joint_line_reference",
    "joint_path_reference",
    "joint_reference",
    "plan_reference",
]
