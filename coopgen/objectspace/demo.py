"""``coopgen demo two-arms``: two real arms carry a 2 kg box along the scenario's pose path
(``scenario.py``) under the adaptive, the robust and the computed-torque law, on coopgen's own
plant (the cell's model) and on MuJoCo (both arms from their URDFs by MuJoCo's compiler, the box a
free body, two welds). It writes each run's log (``<law>-<plant>.npz``), the figures, and
``results.md`` / ``results.json`` with the table comparing the laws.

The cell system is loaded by name (``$COOPGEN_PATH``) or derived first from its shipped
description (``derivation/models/cells/<system>.toml``, the derive extra) into ``<out>/systems``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..model import load_model
from ..systems import find_system
from . import scenario
from .model import CellModel
from .simulate import CellLog, simulate_cell

PLANTS = ("own", "mujoco")
INTERNAL_GAIN = 100.0  # 1/s: the integral regulation of the internal wrench on MuJoCo (10 ms)
SETTLE = 0.1  # s: the internal wrench is compared with its command from then on


def shipped_description(system: str) -> Path:
    try:
        import coopgen_derive
    except ImportError as exc:
        raise InputError(
            f"deriving {system!r} needs the derive extra: pip install 'coopgen[derive]' ({exc})"
        ) from None
    path = Path(coopgen_derive.__file__).resolve().parent / "models" / "cells" / f"{system}.toml"
    if not path.is_file():
        raise InputError(f"system {system!r}: no shipped cell description {path.name}")
    return path


def shipped_cell(system: str) -> Path | None:
    """The shipped description of the cell ``system``, or None (no such cell, or no derive extra)."""
    try:
        return shipped_description(system)
    except InputError:
        return None


def cell_model(system: str, out: Path, log: Callable[[str], None], backend: str = "casadi") -> CellModel:
    """The cell ``system`` on ``backend``: found by name, else derived into ``out/systems``
    (incremental)."""
    try:
        folder = find_system(system)
    except ValueError:
        from coopgen_derive.generate import generate  # the derive extra (checked just before)

        description = shipped_description(system)
        log(f"deriving {system} from {description.name} into {out / 'systems'} ...")
        generate(out / "systems", [description], log=log)
        folder = out / "systems" / system
    if backend == "c":
        log(f"loading {system} on the C backend (its C is compiled once, about a minute, then cached) ...")
    model = load_model(folder, backend=backend)
    if not isinstance(model, CellModel):
        raise InputError(f"system {system!r} is a {model.kind} system, not a cell")
    return model


def internal_error(measured: np.ndarray | None, command: np.ndarray, t: np.ndarray) -> float:
    """max |measured - command| / |command| once the regulation has settled (t >= SETTLE)."""
    if measured is None:
        return float("nan")
    return float(np.abs(measured[t >= SETTLE] - command).max() / np.abs(command).max())


def run_one(
    model: CellModel, name: str, plant: str, duration: float | None
) -> tuple[CellLog, np.ndarray | None, float]:
    ctrl = scenario.controllers(model)[name]
    path = scenario.demo_path(model)
    params = scenario.parameters(model)
    t0 = time.perf_counter()
    if plant == "own":
        log = simulate_cell(model, path, ctrl, params.true, duration, internal=scenario.INTERNAL)
        return log, None, time.perf_counter() - t0
    from .mujoco_loop import run_mujoco  # MuJoCo is optional

    log, measured = run_mujoco(
        model, path, ctrl, duration, internal=scenario.INTERNAL, internal_gain=INTERNAL_GAIN
    )
    return log, measured, time.perf_counter() - t0


def row(
    model: CellModel, name: str, plant: str, log: CellLog, measured: np.ndarray | None, seconds: float
) -> dict:
    box = scenario.object_block(model)
    out: dict[str, Any] = {"law": name, "plant": plant, **log.metrics(), "seconds": round(seconds, 1)}
    out["internal_wrench_error"] = internal_error(measured, log.internal[0], log.t)
    if "pi_hat" in log.signals:
        out["object_mass_estimate_kg"] = float(log.pi_hat[-1, box.start])
    out["V_increase"] = float(np.diff(log.V).max())
    return out


COLUMNS = (
    ("law", "law", "{}"),
    ("plant", "plant", "{}"),
    ("max_position_error_mm", "max position error (mm)", "{:.3f}"),
    ("rms_position_error_mm", "RMS position error (mm)", "{:.3f}"),
    ("max_orientation_error_deg", "max orientation error (deg)", "{:.4f}"),
    ("final_position_error_mm", "final position error (mm)", "{:.4f}"),
    ("max_joint_torque_Nm", "max joint torque (N m)", "{:.1f}"),
    ("internal_wrench_error", "internal wrench error after 0.1 s (rel.)", "{:.3f}"),
    ("seconds", "run time (s)", "{}"),
)


def table(rows: list[dict]) -> str:
    head = "| " + " | ".join(label for _, label, _ in COLUMNS) + " |"
    rule = "|" + "|".join("---" for _ in COLUMNS) + "|"
    body = []
    for r in rows:
        cells = [
            fmt.format(r[key]) if not (isinstance(r[key], float) and np.isnan(r[key])) else "-"
            for key, _, fmt in COLUMNS
        ]
        body.append("| " + " | ".join(cells) + " |")
    return "\n".join([head, rule, *body])


def run_demo(
    out: Path,
    system: str = "two-panda",
    plants: tuple[str, ...] = PLANTS,
    duration: float | None = None,
    plots: bool = True,
    log: Callable[[str], None] = print,
    backend: str = "casadi",
) -> dict:
    """Run the scenario on ``plants`` and write everything into ``out``; returns results.json.
    On ``backend`` "c" the own-plant runs are the cell's whole-run C."""
    bad = [p for p in plants if p not in PLANTS]
    if bad:
        raise InputError(f"plants: {bad[0]!r} is not one of {', '.join(PLANTS)}")
    model = cell_model(system, out, log, backend)  # an unknown cell is refused before out is created
    out.mkdir(parents=True, exist_ok=True)
    rows, logs = [], {}
    for name in scenario.controllers(model):
        for plant in plants:
            log(f"  {system}: {name} on {plant} ...")
            run, measured, seconds = run_one(model, name, plant, duration)
            logs[name, plant] = (run, measured)
            save_log(out / f"{name}-{plant}.npz", run, measured)
            rows.append(row(model, name, plant, run, measured, seconds))
    results = {
        "system": system,
        "path": scenario.demo_path(model).name,
        "internal_command": list(scenario.INTERNAL),
        "rows": rows,
        "sizes": {
            "n": model.n,
            "nx": model.nx,
            "arm_joints": model.m,
            "parameters": model.n_params,
            "base_parameters": len(model.base_parameters),
        },  # fmt: skip
    }
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    text = f"# {system}: {results['path']}\n\n{table(rows)}\n"
    (out / "results.md").write_text(text)
    if plots:
        from .demo_figures import figures

        figures(model, logs, out)
    return results


def save_log(path: Path, log: CellLog, measured: np.ndarray | None) -> None:
    arrays = {k: v for k, v in vars(log).items() if isinstance(v, np.ndarray)}
    arrays.update({f"signal_{k}": v for k, v in log.signals.items()})
    arrays.update(position_error=log.position_error, orientation_error=log.orientation_error)
    if measured is not None:
        arrays["internal_measured"] = measured
    np.savez_compressed(path, **arrays)
