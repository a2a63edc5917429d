"""A run's log as CSV: one row per step, named columns (joint names, the tool's pose)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .tool import ToolTrack, quaternions

if TYPE_CHECKING:
    from ..model import Model
    from ..sim import SimulationLog


def columns(model: Model, log: SimulationLog, tool: ToolTrack) -> dict[str, np.ndarray]:
    """The CSV's columns by name: t; per joint q, q_des, e, qd, tau (and the applied torque when
    saturating); V; the tool's x, y, z (m) and quaternion qw, qx, qy, qz, the reference's, and the
    position (m) and orientation (rad) errors."""
    out: dict[str, np.ndarray] = {"t": log.t}
    names = model.joint_names
    for label, values in (("q", log.q), ("q_des", log.q_des), ("e", log.e), ("qd", log.qd), ("tau", log.tau)):
        for j, name in enumerate(names):
            out[f"{label}_{name}"] = values[:, j]
    if log.saturated is not None:
        applied = np.clip(log.tau, -model.limits.effort, model.limits.effort)
        for j, name in enumerate(names):
            out[f"tau_applied_{name}"] = applied[:, j]
    out["V"] = log.V
    for suffix, p, R in (("", tool.p, tool.R), ("_des", tool.p_des, tool.R_des)):
        for i, axis in enumerate("xyz"):
            out[f"{axis}{suffix}"] = p[:, i]
        quat = quaternions(R)
        for i, part in enumerate(("qw", "qx", "qy", "qz")):
            out[f"{part}{suffix}"] = quat[:, i]
    out["position_error"] = tool.position_error
    out["angle_error"] = tool.angle_error
    return out


def write_csv(path: str | Path, model: Model, log: SimulationLog, tool: ToolTrack) -> Path:
    """Write the columns of :func:`columns`; 17 significant digits, so the numbers are exact."""
    path = Path(path)
    cols = columns(model, log, tool)
    np.savetxt(path, np.column_stack(list(cols.values())), fmt="%.17g", delimiter=",",
               header=",".join(cols), comments="")  # fmt: skip
    return path
