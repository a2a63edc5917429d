"""The figures of a run's summary: joint errors, the tool's errors over the run and after the
first ``SETTLE`` seconds, where the effort limits clipped the torque, the planner's notes."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .tool import ToolTrack

if TYPE_CHECKING:
    from ..model import Model
    from ..sim import SimulationLog

SETTLE = 0.5  # s: "after the transient" in the summary


def summarise(model: Model, log: SimulationLog, tool: ToolTrack, notes: list[str]) -> dict[str, Any]:
    late = log.t >= SETTLE - 1e-12
    out: dict[str, Any] = {
        "system": log.system,
        "controller": log.controller,
        "path": log.path,
        "dt": log.dt,
        "t_end": float(log.t[-1]) if len(log.t) else 0.0,
        "complete": not log.message,
        "message": log.message,
        "joints": model.joint_names,
        "metrics": log.metrics() if len(log.t) else None,
        "tool": {
            "max_position_error_mm": float(tool.position_error.max() * 1e3) if len(log.t) else None,
            "max_angle_error_deg": float(np.degrees(tool.angle_error.max())) if len(log.t) else None,
            "orientation_task": tool.orientation_task,
        },
        "notes": list(notes),
    }
    if np.any(late):
        out["tool"]["max_position_error_after_settle_mm"] = float(tool.position_error[late].max() * 1e3)
        out["tool"]["max_angle_error_after_settle_deg"] = float(np.degrees(tool.angle_error[late].max()))
        out["tool"]["settle_s"] = SETTLE
    if log.saturated is not None:
        hit = log.saturated.any(axis=1)
        out["saturation"] = {
            "steps_clipped": int(hit.sum()),
            "first_t": float(log.t[np.argmax(hit)]) if hit.any() else None,
            "joints": [model.joint_names[j] for j in np.flatnonzero(log.saturated.any(axis=0))],
        }
        if hit.any():
            out["notes"].append(
                f"the effort limits clipped the torque on {out['saturation']['joints']} in "
                f"{int(hit.sum())} steps, first at t = {out['saturation']['first_t']:.4f} s"
            )
    return out


def markdown(summary: dict[str, Any], scenario_text: str, figures: list[str]) -> str:
    """results.md: what ran, the numbers, the notes and the figures."""
    m, tool = summary["metrics"], summary["tool"]
    lines = [
        f"# {summary['system']}: {summary['controller']} on the {summary['path']} path",
        "",
        f"RK4, dt = {summary['dt']:g} s, 0..{summary['t_end']:g} s"
        + ("" if summary["complete"] else f". **Stopped early**: {summary['message']}"),
        "",
    ]
    if m is not None:
        lines += ["| joint | max abs error | RMS error | max abs error, last second | max abs torque (N m) |",
                  "|---|---|---|---|---|"]  # fmt: skip
        for j, name in enumerate(summary["joints"]):
            lines.append(
                f"| {name} | {m['max_abs_error_deg'][j]:.4g} deg | {m['rms_error_deg'][j]:.4g} deg | "
                f"{m['final_abs_error_deg'][j]:.4g} deg | {m['max_abs_torque'][j]:.4g} |"
            )
        lines.append("")
    if tool["max_position_error_mm"] is not None:
        what = "orientation error" if tool["orientation_task"] else "orientation against q_d's"
        lines.append(
            f"Tool: position error up to {tool['max_position_error_mm']:.4g} mm, {what} up to "
            f"{tool['max_angle_error_deg']:.4g} deg" + (_settled(tool) if "settle_s" in tool else ".")
        )
        lines.append("")
    if summary["notes"]:
        lines += ["## Notes", ""] + [f"- {n}" for n in summary["notes"]] + [""]
    if figures:
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    lines += ["## Scenario", "", "```toml", scenario_text.rstrip(), "```", ""]
    return "\n".join(lines)


def _settled(tool: dict[str, Any]) -> str:
    mm, deg = tool["max_position_error_after_settle_mm"], tool["max_angle_error_after_settle_deg"]
    return f"; after the first {tool['settle_s']:g} s up to {mm:.4g} mm and {deg:.4g} deg."
