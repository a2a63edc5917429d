"""``results.md``: the per-case figures, the paper's claims decided from them, and the printed
regressor's bias."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..sim import SimulationLog

PATHS = ("line", "semicircle")
TITLES = {"adaptive": "adaptive", "robust": "robust", "computed_torque": "computed torque"}


def significant(x: float, digits: int = 4) -> float:
    return float(f"{x:.{digits}g}")


def claims(
    results: dict[str, Any], logs: dict[str, dict[str, SimulationLog]], final_window: float
) -> list[dict[str, Any]]:
    """The paper's claims (Section VIII), each decided by the measured figures."""
    out: list[dict[str, Any]] = []

    def add(claim: str, holds: bool, evidence: str) -> None:
        out.append({"claim": claim, "holds": bool(holds), "evidence": evidence})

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
    for kind in ("adaptive", "robust"):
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
        last = np.degrees(np.abs(log.e[log.t >= log.t[-1] - final_window - 1e-12]).max(axis=0))
        add(
            f"{path}: adaptive tracking converges (max |e| in the last second below |e| at 1 s, all joints)",
            bool(np.all(last < at_1s)),
            "last second / at 1 s (deg): "
            + ", ".join(f"joint {j + 1}: {last[j]:.3g} / {at_1s[j]:.3g}" for j in range(len(last))),
        )
    return out


def results_markdown(results: dict[str, Any]) -> str:
    """The comparison table, the claims and the printed-regressor row."""
    lines = [
        f"# Adaptive, robust and computed-torque control of `{results['system']}` (Figs. 2-7)",
        "",
        f"RK4, dt = {results['dt']:g} s, 0..{results['duration']:g} s; quintic time law T = "
        f"{results['scenario']['T']:g} s. Plant: true pi = table2. Adaptive: "
        f"{results['scenario']['adaptive']}. Robust: {results['scenario']['robust']}. Computed torque: "
        f"{results['scenario'].get('computed_torque', 'not run')}. Errors e = q_d - q "
        f'in degrees; "final" = max |e| over the last {results["final_window"]:g} s; torques in N m.',
        "",
    ]
    for path in PATHS:
        kinds = [k for k in results.get("controllers", ["adaptive", "robust"]) if k in results[path]]
        lines += [
            f"## {path}",
            "",
            "| figure | joint | " + " | ".join(TITLES.get(k, k) for k in kinds) + " | best |",
            "|---|---|" + "---|" * len(kinds) + "---|",
        ]
        for key, label in (
            ("max_abs_error_deg", "max abs error (deg)"),
            ("rms_error_deg", "RMS error (deg)"),
            ("final_abs_error_deg", "final abs error (deg)"),
            ("max_abs_torque", "max abs torque (N m)"),
        ):
            for j in range(len(results[path][kinds[0]][key])):
                values = [results[path][k][key][j] for k in kinds]
                low = min(values)
                best = [TITLES.get(k, k) for k, v in zip(kinds, values) if v == low]
                cells = " | ".join(f"{v:.4g}" for v in values)
                lines.append(f"| {label} | {j + 1} | {cells} | {best[0] if len(best) == 1 else 'equal'} |")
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
