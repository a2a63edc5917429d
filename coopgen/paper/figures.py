"""The figures of ``coopgen reproduce``: Figs. 2-7 (one per joint and path, every controller on one
axes), pi_hat(t) and V(t) per path, and per case the joints against their reference and the torque
with its limits."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..plots import error_figure, lyapunov_figure, parameter_figure
from ..report.figures import joints_figure, torque_figure
from .scenario import FIGURES

if TYPE_CHECKING:
    from ..model import Model
    from ..sim import SimulationLog


def reproduce_figures(logs: dict[str, dict[str, SimulationLog]], out: Path, model: Model) -> list[str]:
    """Figs. 2-7 (one per joint and path), pi_hat(t) and V(t) per path; returns the file names."""
    names = []
    for path, by_ctrl in logs.items():
        for j in range(model.n):
            number = FIGURES.get((path, j))
            stem = f"fig{number}_" if number else ""
            title = (
                f"Fig. {number}: " if number else ""
            ) + f"tracking error of joint {j + 1}, {path} ({model.name})"
            names.append(error_figure(by_ctrl, j, title, out / f"{stem}{path}_joint{j + 1}.png").name)
        if "adaptive" in by_ctrl:
            f = parameter_figure(
                by_ctrl["adaptive"],
                model,
                f"adaptive estimates, {path} ({model.name})",
                out / f"pi_hat_{path}.png",
            )
            names.append(f.name)
        for kind, log in by_ctrl.items():
            label = f"{path}, {kind} ({model.name})"
            joints = joints_figure(
                model, log, f"joints against the reference, {label}", out / f"joints_{path}_{kind}.png"
            )
            torque = torque_figure(
                model, log.t, log.tau, model.joint_names, f"torque, {label}",
                out / f"torque_{path}_{kind}.png", model.limits.effort,
            )  # fmt: skip
            names += [joints.name, torque.name]
        names.append(
            lyapunov_figure(
                by_ctrl, f"Lyapunov function, {path} ({model.name})", out / f"lyapunov_{path}.png"
            ).name
        )
    return names
