"""Tasks: geometric tool paths, the time law, and the joint reference that follows from them."""

from __future__ import annotations

from .paths import LinePath, QuinticTimeLaw, SemicirclePath, ToolPath, WaypointPath
from .reference import JointReference, TrajectoryError, joint_line_reference, joint_reference

__all__ = [
    "JointReference",
    "LinePath",
    "QuinticTimeLaw",
    "SemicirclePath",
    "ToolPath",
    "TrajectoryError",
    "WaypointPath",
    "joint_line_reference",
    "joint_reference",
]
