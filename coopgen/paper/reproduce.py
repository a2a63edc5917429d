"""The paper's cases, (line, semicircle) x (adaptive, robust, computed torque), with the figure
captions' gains (``scenario.py``), written as plots, ``results.json`` and ``results.md``; every
claim in ``results.md`` is decided by the numbers of this run (``report.py``)."""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..sim import ProgressBar, SimulationLog, reference_times, simulate
from ..tasks.paths import QuinticTimeLaw
from ..tasks.reference import JointReference, joint_reference
from .printed import PRINTED_Y, has_printed_regressor
from .report import claims, results_markdown, significant
from .scenario import CONTROLLERS, DT, DURATION, EPS, GAINS, KPI, PATHS, gains, paper_controller, paper_path

if TYPE_CHECKING:
    from ..model import Model

FINAL_WINDOW = 1.0  # s: "final" figures are over the last second


def run_cases(
    model: Model,
    dt: float = DT,
    duration: float = DURATION,
    progress: bool = False,
    references: dict[str, JointReference] | None = None,
) -> dict[str, dict[str, SimulationLog]]:
    """The paper's runs, keyed path -> controller. ``references``, if given, receives the joint
    reference of each path (for reuse)."""
    _, grid = reference_times(duration, dt)
    logs: dict[str, dict[str, SimulationLog]] = {}
    for path in PATHS:
        ref = joint_reference(model, paper_path(path), grid, QuinticTimeLaw())
        if references is not None:
            references[path] = ref
        logs[path] = {}
        for kind in CONTROLLERS:
            bar = ProgressBar(f"{model.name} {path:10s} {kind:15s}") if progress else None
            log = simulate(
                model, ref, paper_controller(model, kind, path), duration=duration, dt=dt, progress=bar
            )
            log.path = path
            logs[path][kind] = log
    return logs


def printed_bias(
    model: Model,
    dt: float = DT,
    duration: float = DURATION,
    path: str = "line",
    progress: bool = False,
    derived: dict[str, SimulationLog] | None = None,
    reference: JointReference | None = None,
) -> dict[str, dict[str, Any]] | None:
    """Joint-1 steady error over the last second with the printed regressor as the controller's
    model (plant: the derived one), beside the same run with the derived regressor, and the
    static prediction e_1 = -g pi_12,eff / (K_D1 Lambda_1) that the printed y(1,12) = g implies
    (pi_12,eff: the object-mass entry of the parameters the law ends with). ``derived`` (by
    controller) and ``reference``: the runs with the derived regressor and the joint reference of
    this path, if already computed."""
    if not has_printed_regressor(model):
        return None
    ref = reference
    if ref is None:
        ref = joint_reference(model, paper_path(path), reference_times(duration, dt)[1], QuinticTimeLaw())
    k12 = model.param_names.index("pi12")
    out: dict[str, dict[str, Any]] = {}
    for kind in CONTROLLERS:
        ctrl = paper_controller(model, kind, path)
        bar = ProgressBar(f"{model.name} {path:10s} {kind:15s} (printed Y)") if progress else None
        log_p = simulate(model, ref, ctrl, duration=duration, dt=dt, regressor=PRINTED_Y, progress=bar)
        log_d = derived[kind] if derived is not None else simulate(model, ref, ctrl, duration=duration, dt=dt)
        final = log_p.t >= duration - FINAL_WINDOW - 1e-12
        e1 = np.degrees(log_p.e[final, 0])
        e1_d = np.degrees(log_d.e[final, 0])
        pi12 = float(ctrl.bind(model).effective_parameters(log_p.signals)[k12])
        g = gains(kind, path)
        predicted = -math.degrees(model.gravity * pi12 / (g["kd"][0] * g["lam"][0]))
        out[kind] = {
            "joint1_mean_error_deg": float(e1.mean()),
            "joint1_error_spread_deg": float(e1.max() - e1.min()),
            "derived_joint1_mean_error_deg": float(e1_d.mean()),
            "predicted_joint1_bias_deg": predicted,
            "pi12_effective": pi12,
            "final_abs_error_deg": np.degrees(np.abs(log_p.e[final]).max(axis=0)).tolist(),
        }
    return out


def run_figures(log: SimulationLog) -> dict[str, Any]:
    """The figures results.json reports for one run, unrounded: per joint the errors and the
    largest torque (``SimulationLog.metrics`` over the last second), and the torque's variation."""
    fig: dict[str, Any] = log.metrics(FINAL_WINDOW)
    fig["torque_variation"] = float(np.abs(np.diff(log.tau, axis=0)).sum())
    return fig


def summarise(logs: dict[str, dict[str, SimulationLog]]) -> dict[str, Any]:
    """results.json's per-case figures (rounded to four significant digits)."""
    out: dict[str, Any] = {}
    for path, by_ctrl in logs.items():
        out[path] = {}
        for kind, log in by_ctrl.items():
            fig = run_figures(log)
            out[path][kind] = {
                k: significant(v) if isinstance(v, float) else [significant(x) for x in v]
                for k, v in fig.items()
            }
    return out


def _rounded(bias: dict[str, dict[str, Any]] | None) -> dict[str, Any] | None:
    if bias is None:
        return None
    return {
        k: {
            f: (significant(x) if isinstance(x, float) else [significant(y) for y in x]) for f, x in v.items()
        }
        for k, v in bias.items()
    }


def reproduce(
    out_dir: str | Path,
    system: str = "paper",
    dt: float = DT,
    plots: bool = True,
    progress: bool = True,
    save_logs: bool = False,
    backend: str = "casadi",
) -> dict[str, Any]:
    """Run the cases and the printed-regressor row on ``system`` (loaded on ``backend``); write
    everything into ``out_dir``; return the content of results.json."""
    from ..model import load_model

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    model = load_model(system, backend=backend)
    references: dict[str, JointReference] = {}
    logs = run_cases(model, dt=dt, progress=progress, references=references)
    results: dict[str, Any] = {
        "system": model.name,
        "dt": dt,
        "duration": DURATION,
        "final_window": FINAL_WINDOW,
        "controllers": list(CONTROLLERS),
        "scenario": {
            "plant": "table2",
            "adaptive": "pi_hat(0) = table3, projection onto [table2, table3]",
            "robust": "pi0 = table3, rho = table4, eps_i = 1",
            "computed_torque": "pi0 = table3 fixed, the adaptive law's Lambda and K_D",
            "gains": GAINS,
            "kpi": KPI[: model.n_params],
            "eps": EPS,
            "T": QuinticTimeLaw().T,
        },
    }
    results.update(summarise(logs))
    bias = printed_bias(model, dt=dt, progress=progress, derived=logs["line"], reference=references["line"])
    results["printed_regressor"] = _rounded(bias)
    results["claims"] = claims(results, logs, FINAL_WINDOW)
    if save_logs:
        for path in PATHS:
            for kind in CONTROLLERS:
                logs[path][kind].save(out / f"log_{path}_{kind}.npz")
    if plots:
        try:
            from .figures import reproduce_figures

            results["figures"] = reproduce_figures(logs, out, model)
        except RuntimeError as exc:  # no matplotlib: everything but the figures
            results["figures_skipped"] = str(exc)
            print(f"coopgen reproduce: figures skipped: {exc}", file=sys.stderr)
    results["elapsed_s"] = round(time.perf_counter() - t0, 2)
    results["platform"] = platform.python_implementation() + " " + platform.python_version()
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "results.md").write_text(results_markdown(results))
    return results
