"""A sweep end to end: draw the runs, run them in chunks on an executor with a progress bar, write
``runs.parquet`` (one row per run, in run order: its inputs and the figures of results.json),
``sweep.json`` (the settings, the counts and the throughput) and ``summary.png`` (the distribution
of each joint's errors per controller)."""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..control import resolve_parameters
from ..errors import InputError
from ..model import load_model
from ..scenario import default_scenario
from ..scenario.build import plant_parameters
from ..sim.progress import ProgressBar
from .executors import cores, executor
from .records import write_parquet
from .runner import STATUS, SweepSpec, check_spec
from .sampling import draw_samples

CHUNKS_PER_WORKER = 8  # enough chunks for an even finish, few enough that shipping them is cheap


def chunked(items: list[Any], size: int) -> list[list[Any]]:
    return [items[i : i + size] for i in range(0, len(items), size)]


def progress_bar(total: int, label: str) -> Any:
    """tqdm (runs per second and the time left, on a terminal or in a log) when installed, else
    the project's plain bar."""
    try:
        from tqdm import tqdm
    except ImportError:
        bar = ProgressBar(label)
        count = [0]

        def update(k: int) -> None:
            count[0] += k
            bar(count[0] / total)

        return update
    t = tqdm(total=total, desc=label, unit="run", mininterval=0.5)
    return t.update


def run_sweep(
    spec: SweepSpec, out: Path, samples: int, seed: int, base_plant: Any, ranges: Path | None = None,
    grid: Path | None = None, executor_name: str = "local", scheduler: str | None = None,
    workers: int | None = None, progress: bool = True, plot: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Run the sweep and write its files into ``out``; returns the content of sweep.json.
    ``base_plant``: the parameters that are not drawn (a set name, numbers, or a comma-separated
    string of numbers; None: the system's default scenario's plant)."""
    check_spec(spec)
    model = load_model(spec.system, backend=spec.backend)
    if base_plant is None:
        sc = default_scenario(model)
        named = sc.table("plant").get("parameters")
        scaled = sc.table("plant").get("scale", 1.0) != 1.0
        base_plant = named if isinstance(named, str) and not scaled else plant_parameters(sc, model).tolist()
    if isinstance(base_plant, str) and base_plant not in model.param_sets:
        base_plant = _numbers(base_plant)
    base = resolve_parameters(model, base_plant, "--plant")
    runs = draw_samples(model, samples, seed, base, ranges, grid)
    run_on = executor(executor_name, scheduler, workers)
    width = cores() if workers is None else workers
    size = max(1, len(runs) // (max(width, 1) * CHUNKS_PER_WORKER))
    total = len(runs) * len(spec.controllers)
    update = progress_bar(total, f"{spec.system} sweep") if progress else (lambda k: None)
    t0 = time.perf_counter()
    rows = []
    for chunk_rows in run_on(spec, chunked(runs, size)):
        rows.extend(chunk_rows)
        update(len(chunk_rows))
    seconds = time.perf_counter() - t0
    rows.sort(key=lambda r: (r["run"], spec.controllers.index(r["controller"])))
    out.mkdir(parents=True, exist_ok=True)
    settings = {"spec": asdict(spec), "samples": samples, "seed": seed, "base_plant": _plain(base_plant)}
    settings |= {"ranges": str(ranges) if ranges else None, "grid": str(grid) if grid else None}
    write_parquet(rows, out / "runs.parquet", settings, model.name)
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUS}
    summary = settings | {
        "executor": executor_name,
        "workers": None if executor_name == "dask" else width,
        "runs": len(rows),
        "counts": counts,
        "seconds": round(seconds, 3),
        "runs_per_second": round(len(rows) / seconds, 2) if seconds > 0 else None,
    }
    if executor_name != "dask":
        summary["runs_per_second_per_core"] = round(len(rows) / seconds / width, 2) if seconds > 0 else None
    if plot:
        summary["figure"] = _figure(rows, spec, model.n, out)
    (out / "sweep.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _figure(rows: list[dict[str, Any]], spec: SweepSpec, n: int, out: Path) -> str | None:
    try:
        from ..plots import sweep_figure
    except ImportError:  # pragma: no cover - plots itself needs only numpy
        return None
    try:
        return sweep_figure(rows, spec.controllers, n, out / "summary.png").name
    except RuntimeError:  # no matplotlib
        return None


def _numbers(text: str) -> list[float]:
    try:
        return [float(x) for x in text.replace(";", ",").split(",") if x.strip()]
    except ValueError:
        raise InputError(f"--plant {text!r}: neither a parameter set nor comma-separated numbers") from None


def _plain(x: Any) -> Any:
    return x if isinstance(x, str) else [float(v) for v in np.ravel(x)]
