"""The report of one cell run (``coopgen simulate`` of a cell scenario): ``log.npz`` (every
logged array, the object's position and orientation errors, the internal wrench measured on
MuJoCo), ``scenario.toml``, ``summary.json``, ``results.md`` with the demo's table row and, with
``plot``, the demo's figures of this run: the object's path against the reference, its errors,
every joint's torque, the estimates (adaptive) and the internal wrench (MuJoCo)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..objectspace.demo import row, save_log, table

if TYPE_CHECKING:
    from ..scenario.cell import CellRun


def write_cell_report(run: CellRun, out: str | Path, plot: bool = False) -> dict[str, Any]:
    """Write the run's files into ``out``; return the summary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log, model = run.log, run.model
    save_log(out / "log.npz", log, run.measured)
    scenario_file = run.scenario.save(out / "scenario.toml")
    summary: dict[str, Any] = {
        "system": model.name,
        "controller": log.controller,
        "plant": run.plant,
        "duration_s": float(log.t[-1]),
        "dt_s": log.dt,
        "metrics": row(model, log.controller, run.plant, log, run.measured, run.seconds),
    }
    figures: list[str] = []
    if plot and len(log.t) > 1:
        figures = figures_of(run, out)
    summary["figures"] = figures
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    text = [
        f"# {model.name}: {log.controller} on the {run.plant} plant\n",
        table([summary["metrics"]]),
        "",
        *[f"![{name}]({name})" for name in figures],
        "",
        "## Scenario\n",
        "```toml",
        scenario_file.read_text().rstrip(),
        "```",
        "",
    ]
    (out / "results.md").write_text("\n".join(text))
    return summary


def figures_of(run: CellRun, out: Path) -> list[str]:
    from ..objectspace import demo_figures as fig

    logs = {(run.log.controller, run.plant): (run.log, run.measured)}
    made = [fig.path_figure(logs, run.plant, out), fig.error_figure(logs, run.plant, out)]
    if run.measured is not None:
        made.append(fig.internal_figure(logs, out))
    made.append(fig.torque_figure(run.model, run.log, f"{run.log.controller}, {run.plant} plant", out))
    if "pi_hat" in run.log.signals:
        made.append(fig.estimate_figure(run.model, run.log, out))
    return [p.name for p in made]
