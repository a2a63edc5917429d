"""The paper's four cases, (line, semicircle) x (adaptive, robust), with the figure captions' gains,
written as plots, ``results.json`` and ``results.md``.

Scenario (paper-notes): plant = the model with true pi = table2, start on the reference at rest;
adaptive from pi_hat(0) = table3 with projection onto [table2, table3]; robust with pi0 = table3,
rho = table4, eps_i = 1. Every claim in ``results.md`` is decided by the numbers of this run.
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from .simulate import (
    AdaptiveController,
    ProgressBar,
    RobustController,
    SimulationLog,
    reference_times,
    simulate,
)
from .trajectories import JointReference, QuinticTimeLaw, joint_reference, paper_path

if TYPE_CHECKING:
    from .model import Model

PATHS = ("line", "semicircle")
CONTROLLERS = ("adaptive", "robust")
DURATION = 3.0  # s
DT = 1e-4  # s
FINAL_WINDOW = 1.0  # s: "final" figures are over the last second

# Figure captions (paper-notes). K_pi has one entry per parameter of Eq. 33.
GAINS: dict[str, dict[str, dict[str, list[float]]]] = {
    "line": {
        "adaptive": {"lam": [50.0] * 3, "kd": [15.0, 30.0, 10.0]},
        "robust": {"lam": [30.0] * 3, "kd": [25.0, 22.0, 5.0]},
    },
    "semicircle": {
        "adaptive": {"lam": [55.0] * 3, "kd": [30.0, 35.0, 8.0]},
        "robust": {"lam": [30.0] * 3, "kd": [25.0, 15.0, 5.0]},
    },
}
KPI = [0.2] * 6 + [2.0, 2.0] + [8.0] * 4
EPS = 1.0
FIGURES = {
    ("line", 0): 2,
    ("line", 1): 3,
    ("line", 2): 4,
    ("semicircle", 0): 5,
    ("semicircle", 1): 6,
    ("semicircle", 2): 7,
}


def paper_controller(
    model: Model, kind: str, path: str, projection: bool = True, norm_bound: bool = False
) -> AdaptiveController | RobustController:
    """The paper's controller ``kind`` for ``path``, sized to the model's parameters (the first
    entries of K_pi for a model with fewer than twelve)."""
    if path not in GAINS:
        path = "line"  # a user path gets the line's gains
    g = GAINS[path][kind]
    if kind == "adaptive":
        return AdaptiveController(
            lam=g["lam"],
            kd=g["kd"],
            kpi=KPI[: model.n_params],
            pi_hat0="table3",
            pi_lo="table2" if projection else None,
            pi_hi="table3" if projection else None,
        )
    if kind == "robust":
        return RobustController(
            lam=g["lam"], kd=g["kd"], pi0="table3", rho="table4", eps=EPS, norm_bound=norm_bound
        )
    raise ValueError(f"controller {kind!r}: expected 'adaptive' or 'robust'")


def printed_regressor(model: Model) -> ca.Function | None:
    """The appendix's Y as printed (generated/<system>/printed_Y.casadi), if the system has it."""
    path = model.folder / "printed_Y.casadi"
    return ca.Function.load(str(path)) if path.exists() else None


def run_cases(
    model: Model,
    dt: float = DT,
    duration: float = DURATION,
    progress: bool = False,
    references: dict[str, JointReference] | None = None,
) -> dict[str, dict[str, SimulationLog]]:
    """The four runs of the paper, keyed path -> controller. ``references``, if given, receives
    the joint reference of each path (for reuse)."""
    steps, grid = reference_times(duration, dt)
    logs: dict[str, dict[str, SimulationLog]] = {}
    for path in PATHS:
        ref = joint_reference(model, paper_path(path), grid, QuinticTimeLaw())
        if references is not None:
            references[path] = ref
        logs[path] = {}
        for kind in CONTROLLERS:
            bar = ProgressBar(f"{model.name} {path:10s} {kind:8s}") if progress else None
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
    (pi_12,eff = the final pi_hat_12 for the adaptive law, pi0_12 + u_12 for the robust one).
    ``derived`` (by controller) and ``reference``: the runs with the derived regressor and the joint
    reference of this path, if already computed."""
    printed = printed_regressor(model)
    if printed is None:
        return None
    ref = reference
    if ref is None:
        ref = joint_reference(model, paper_path(path), reference_times(duration, dt)[1], QuinticTimeLaw())
    out: dict[str, dict[str, Any]] = {}
    for kind in CONTROLLERS:
        ctrl = paper_controller(model, kind, path)
        bar = ProgressBar(f"{model.name} {path:10s} {kind:8s} (printed Y)") if progress else None
        log_p = simulate(model, ref, ctrl, duration=duration, dt=dt, regressor=printed, progress=bar)
        log_d = derived[kind] if derived is not None else simulate(model, ref, ctrl, duration=duration, dt=dt)
        final = log_p.t >= duration - FINAL_WINDOW - 1e-12
        e1 = np.degrees(log_p.e[final, 0])
        e1_d = np.degrees(log_d.e[final, 0])
        if kind == "adaptive":
            pi12 = float(log_p.pi_hat[-1, -1])  # type: ignore[index]
        else:
            pi12 = float(model.param_sets["table3"][-1] + log_p.u[-1, -1])  # type: ignore[index]
        g = GAINS[path][kind]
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


def significant(x: float, digits: int = 4) -> float:
    return float(f"{x:.{digits}g}")


def _claims(results: dict[str, Any], logs: dict[str, dict[str, SimulationLog]]) -> list[dict[str, Any]]:
    """The paper's claims (Section VIII), each decided by the measured figures."""
    claims = []

    def add(claim: str, holds: bool, evidence: str) -> None:
        claims.append({"claim": claim, "holds": bool(holds), "evidence": evidence})

    for path in PATHS:
        a, r = results[path]["adaptive"], results[path]["robust"]
        worst = max(max(a["max_abs_error_deg"]), max(r["max_abs_error_deg"]))
        add(
            f"{path}: the tracking error is small for both controllers (below 1 deg on every joint)",
            worst < 1.0,
            f"largest |e| over both controllers and all joints: {worst:.3g} deg",
        )
        better = [a["rms_error_deg"][j] < r["rms_error_deg"][j] for j in range(3)]
        add(
            f"{path}: adaptive tracks better than robust (smaller RMS error on every joint)",
            all(better),
            "RMS adaptive / robust (deg): "
            + ", ".join(
                f"joint {j + 1}: {a['rms_error_deg'][j]:.3g} / {r['rms_error_deg'][j]:.3g}" for j in range(3)
            ),
        )
        better_max = [a["max_abs_error_deg"][j] < r["max_abs_error_deg"][j] for j in range(3)]
        add(
            f"{path}: adaptive has the smaller peak error on every joint",
            all(better_max),
            "max |e| adaptive / robust (deg): "
            + ", ".join(
                f"joint {j + 1}: {a['max_abs_error_deg'][j]:.3g} / {r['max_abs_error_deg'][j]:.3g}"
                for j in range(3)
            ),
        )
        final = [a["final_abs_error_deg"][j] < r["final_abs_error_deg"][j] for j in range(3)]
        add(
            f"{path}: adaptive has the best final tracking accuracy (last second, every joint)",
            all(final),
            "max |e| over the last second adaptive / robust (deg): "
            + ", ".join(
                f"joint {j + 1}: {a['final_abs_error_deg'][j]:.3g} / {r['final_abs_error_deg'][j]:.3g}"
                for j in range(3)
            ),
        )
        smooth = a["torque_variation"] < r["torque_variation"]
        add(
            f"{path}: adaptive has the smoother torque (smaller total variation of tau)",
            smooth,
            f"sum over joints of the total variation of tau: adaptive {a['torque_variation']:.4g} N m, "
            f"robust {r['torque_variation']:.4g} N m",
        )
    for kind in CONTROLLERS:
        rl = [results["line"][kind]["rms_error_deg"][j] for j in range(3)]
        rs = [results["semicircle"][kind]["rms_error_deg"][j] for j in range(3)]
        ratio = max(max(x / y, y / x) for x, y in zip(rl, rs))
        add(
            f"{kind}: no marked difference between the two paths (RMS errors within a factor of 2)",
            ratio < 2.0,
            f"largest ratio of per-joint RMS errors, line vs semicircle: {ratio:.3g}",
        )
    for path in PATHS:
        log = logs[path]["adaptive"]
        at_1s = np.degrees(np.abs(log.e[np.searchsorted(log.t, 1.0)]))
        last = np.degrees(np.abs(log.e[log.t >= log.t[-1] - FINAL_WINDOW - 1e-12]).max(axis=0))
        add(
            f"{path}: adaptive tracking converges (max |e| in the last second below |e| at 1 s, all joints)",
            bool(np.all(last < at_1s)),
            "last second / at 1 s (deg): "
            + ", ".join(f"joint {j + 1}: {last[j]:.3g} / {at_1s[j]:.3g}" for j in range(len(last))),
        )
    return claims


def summarise(logs: dict[str, dict[str, SimulationLog]]) -> dict[str, Any]:
    """results.json's per-case figures (rounded to four significant digits)."""
    out: dict[str, Any] = {}
    for path, by_ctrl in logs.items():
        out[path] = {}
        for kind, log in by_ctrl.items():
            m = log.metrics(FINAL_WINDOW)
            fig = {k: [significant(x) for x in v] for k, v in m.items()}
            fig["torque_variation"] = significant(float(np.abs(np.diff(log.tau, axis=0)).sum()))
            out[path][kind] = fig
    return out


def reproduce(
    out_dir: str | FilePath,
    system: str = "paper",
    dt: float = DT,
    plots: bool = True,
    progress: bool = True,
    save_logs: bool = False,
) -> dict[str, Any]:
    """Run the four cases and the printed-regressor row on ``system``; write everything into
    ``out_dir``; return the content of results.json."""
    from .model import load_model

    out = FilePath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    model = load_model(system)
    references: dict[str, JointReference] = {}
    logs = run_cases(model, dt=dt, progress=progress, references=references)
    results: dict[str, Any] = {
        "system": model.name,
        "dt": dt,
        "duration": DURATION,
        "final_window": FINAL_WINDOW,
        "scenario": {
            "plant": "table2",
            "adaptive": "pi_hat(0) = table3, projection onto [table2, table3]",
            "robust": "pi0 = table3, rho = table4, eps_i = 1",
            "gains": GAINS,
            "kpi": KPI[: model.n_params],
            "T": QuinticTimeLaw().T,
        },
    }
    results.update(summarise(logs))
    bias = printed_bias(model, dt=dt, progress=progress, derived=logs["line"], reference=references["line"])
    results["printed_regressor"] = (
        {
            k: {
                f: (significant(x) if isinstance(x, float) else [significant(y) for y in x])
                for f, x in v.items()
            }
            for k, v in bias.items()
        }
        if bias is not None
        else None
    )
    results["claims"] = _claims(results, logs)
    if save_logs:
        for path in PATHS:
            for kind in CONTROLLERS:
                logs[path][kind].save(out / f"log_{path}_{kind}.npz")
    if plots:
        try:
            from . import plots as plotting

            results["figures"] = plotting.reproduce_figures(logs, out, model)
        except RuntimeError as exc:  # no matplotlib: everything but the figures
            results["figures_skipped"] = str(exc)
            print(f"coopgen reproduce: figures skipped: {exc}", file=sys.stderr)
    results["elapsed_s"] = round(time.perf_counter() - t0, 2)
    results["platform"] = platform.python_implementation() + " " + platform.python_version()
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "results.md").write_text(results_markdown(results))
    return results


def results_markdown(results: dict[str, Any]) -> str:
    """The comparison table, the claims and the printed-regressor row."""
    lines = [
        f"# Adaptive vs robust control of `{results['system']}` (Figs. 2-7)",
        "",
        f"RK4, dt = {results['dt']:g} s, 0..{results['duration']:g} s; quintic time law T = "
        f"{results['scenario']['T']:g} s. Plant: true pi = table2. Adaptive: "
        f"{results['scenario']['adaptive']}. Robust: {results['scenario']['robust']}. Errors e = q_d - q "
        f'in degrees; "final" = max |e| over the last {results["final_window"]:g} s; torques in N m.',
        "",
    ]
    for path in PATHS:
        a, r = results[path]["adaptive"], results[path]["robust"]
        lines += [
            f"## {path}",
            "",
            "| figure | joint | adaptive | robust | better |",
            "|---|---|---|---|---|",
        ]
        for key, label in (
            ("max_abs_error_deg", "max abs error (deg)"),
            ("rms_error_deg", "RMS error (deg)"),
            ("final_abs_error_deg", "final abs error (deg)"),
            ("max_abs_torque", "max abs torque (N m)"),
        ):
            for j in range(3):
                best = "adaptive" if a[key][j] < r[key][j] else "robust" if r[key][j] < a[key][j] else "equal"
                lines.append(f"| {label} | {j + 1} | {a[key][j]:.4g} | {r[key][j]:.4g} | {best} |")
        lines.append("")
    lines += ["## The paper's claims, measured", "", "| claim | holds | evidence |", "|---|---|---|"]
    for c in results["claims"]:
        claim, evidence = (c[k].replace("|", "\\|") for k in ("claim", "evidence"))
        lines.append(f"| {claim} | {'yes' if c['holds'] else '**no**'} | {evidence} |")
    held = sum(c["holds"] for c in results["claims"])
    lines += [
        "",
        f"{held} of {len(results['claims'])} hold. Each row is decided by the figures above, with the "
        "paper's gains and scenario; a **no** is a measured result, not an error of the run.",
        "",
    ]
    pr = results.get("printed_regressor")
    lines += ["## The printed appendix regressor as the controller's model", ""]
    if pr is None:
        lines += ["Not available for this system (no printed_Y in generated/).", ""]
    else:
        lines += [
            "Line path; the controller uses the appendix's Y exactly as printed, the plant is the derived "
            "model. The printed y(1,12) = g puts the object's weight on the yaw joint, which carries no "
            "gravity: a constant torque g pi_12 that only the PD term can hold, hence a steady error "
            "e_1 = -g pi_12 / (K_D1 Lambda_1).",
            "",
            "| controller | joint-1 mean error, last second (deg) | spread (deg) | predicted (deg) "
            "| with the derived Y (deg) |",
            "|---|---|---|---|---|",
        ]
        for kind, row in pr.items():
            lines.append(
                f"| {kind} | {row['joint1_mean_error_deg']:.4g} | {row['joint1_error_spread_deg']:.3g} "
                f"| {row['predicted_joint1_bias_deg']:.4g} | {row['derived_joint1_mean_error_deg']:.3g} |"
            )
        lines.append("")
    if "figures" in results:
        lines += ["## Figures", ""] + [f"- `{f}`" for f in results["figures"]] + [""]
    if "figures_skipped" in results:
        lines += ["## Figures", "", f"Skipped: {results['figures_skipped']}", ""]
    lines.append(f"Computed in {results.get('elapsed_s', 0):.1f} s.")
    return "\n".join(lines) + "\n"
