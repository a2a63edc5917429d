"""Reports of a run: the log as npz and CSV with the tool's pose, the figures, results.md."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control import CONTROLLERS
from .csv_log import write_csv
from .summary import markdown, summarise
from .tool import ToolTrack, quaternions, track

if TYPE_CHECKING:
    from ..scenario import ScenarioRun

__all__ = ["ToolTrack", "figures_of", "quaternions", "track", "write_report"]


def write_report(run: ScenarioRun, out: str | Path, plot: bool = False) -> dict[str, Any]:
    """Write ``log.npz`` and ``log.csv`` (with the tool pose), ``scenario.toml``,
    ``summary.json``, ``results.md`` and, with ``plot``, the figures into ``out``; return the
    summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model, log = run.model, run.log
    tool = track(model, log, run.reference)
    extra = {"tool_p": tool.p, "tool_R": tool.R, "tool_p_des": tool.p_des, "tool_R_des": tool.R_des}
    log.save(out / "log.npz", extra=extra)
    write_csv(out / "log.csv", model, log, tool)
    scenario_file = run.scenario.save(out / "scenario.toml")
    summary = summarise(model, log, tool, run.notes)
    figures: list[str] = []
    if plot and len(log.t) > 1:
        figures = figures_of(run, tool, out)
    summary["figures"] = figures
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "results.md").write_text(markdown(summary, scenario_file.read_text(), figures))
    return summary


def figures_of(run: ScenarioRun, tool: ToolTrack, out: Path) -> list[str]:
    """Every figure of the run, written into ``out``; returns the file names."""
    from . import figures as fig

    model, log = run.model, run.log
    label = f"{model.name}, {log.controller}, {log.path}"
    made = [
        fig.joints_figure(model, log, f"joints against the reference ({label})", out / "joints.png"),
        fig.error_figure(model, log, tool, f"tracking error ({label})", out / "error.png"),
        fig.torque_figure(
            model,
            log.t,
            log.tau,
            model.joint_names,
            f"commanded torque and effort limits ({label})",
            out / "torque.png",
            model.limits.effort,
        ),  # fmt: skip
    ]
    ctrl = CONTROLLERS[log.controller]
    plant = _plant(run)
    if ctrl.state is not None and ctrl.state.parameters:
        values = log.signals[ctrl.state.name]
        made.append(fig.parameter_figure(model, log.t, values, ctrl.state.name, plant,
                                         f"estimates ({label})", out / "parameters.png"))  # fmt: skip
    elif "u" in log.signals:
        pi0 = np.asarray(run.scenario.table(log.controller).get("pi0", "nominal"), dtype=object)
        base = model.param_sets[str(pi0)] if pi0.ndim == 0 else np.asarray(pi0, dtype=float)
        title = f"robust law's parameters ({label})"
        values = base + log.signals["u"]
        made.append(
            fig.parameter_figure(model, log.t, values, "pi0 + u", plant, title, out / "parameters.png")
        )
    made.append(
        fig.lyapunov_figure(log, ctrl.lyapunov_latex, f"Lyapunov function ({label})", out / "lyapunov.png")
    )
    made.append(fig.tool_path_figure(tool, f"tool path ({label})", out / "tool_path.png"))
    if log.tau_arms is not None:
        arms = model.info.cooperative.arms  # type: ignore[union-attr]
        names = [f"arm {a.name}: {j}" for a in arms for j in range(1, a.n_joints + 1)]
        title = f"every arm's joint torques ({label})"
        made.append(fig.torque_figure(model, log.t, log.tau_arms, names, title, out / "arm_torques.png"))
    return [p.name for p in made]


def _plant(run: ScenarioRun) -> np.ndarray:
    from ..scenario.build import plant_parameters

    return plant_parameters(run.scenario, run.model)
