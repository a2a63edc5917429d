"""PNG figures of simulation logs (matplotlib, the ``plots`` extra; nothing else needs it)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .control import CONTROLLERS

if TYPE_CHECKING:
    from .model import Model
    from .sim import SimulationLog

COLOURS = {"adaptive": "tab:blue", "robust": "tab:red", "computed_torque": "tab:green"}
MAX_POINTS = 4000  # per curve: a 3 s run at dt = 1e-4 drawn every 0.75 ms looks the same and saves seconds
STYLES = {"adaptive": "-", "robust": "--", "computed_torque": ":"}


def pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise RuntimeError("plots need matplotlib: pip install 'coopgen[plots]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _every(log: SimulationLog) -> slice:
    return slice(None, None, max(1, int(np.ceil(len(log.t) / MAX_POINTS))))


def error_figure(logs: dict[str, SimulationLog], joint: int, title: str, path: str | Path) -> Path:
    """Tracking error e_j = q_d,j - q_j (degrees) of every controller in ``logs`` on one axes."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.8), dpi=120)
    for kind, log in logs.items():
        k = _every(log)
        ax.plot(
            log.t[k],
            np.degrees(log.e[k, joint]),
            STYLES.get(kind, "-"),
            color=COLOURS.get(kind),
            lw=1.4,
            label=kind,
        )
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"$e_{joint + 1} = q_{{d,{joint + 1}}} - q_{joint + 1}$ (deg)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def parameter_figure(
    log: SimulationLog,
    model: Model,
    title: str,
    path: str | Path,
    signal: str = "pi_hat",
    true: str | None = "table2",
    bound: str | None = "table3",
) -> Path:
    """A parameter-sized signal of a run (the adaptive law's pi_hat by default), one panel per
    parameter, with the true value and a bound where the model has those parameter sets."""
    plt = pyplot()
    values = log.signals[signal]
    p = values.shape[1]
    cols = 4
    rows = int(np.ceil(p / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(11.0, 2.2 * rows + 0.6), dpi=110, sharex=True)
    true_values = model.param_sets.get(true) if true else None
    upper = model.param_sets.get(bound) if bound else None
    for i, ax in enumerate(np.atleast_1d(axes).ravel()):
        if i >= p:
            ax.set_visible(False)
            continue
        k = _every(log)
        ax.plot(log.t[k], values[k, i], color=COLOURS.get(log.controller), lw=1.4, label=signal)
        if true_values is not None:
            ax.axhline(true_values[i], color="k", ls=":", lw=1.0, label=f"true ({true})")
        if upper is not None:
            ax.axhline(upper[i], color="0.5", ls="--", lw=0.8, label=f"bound ({bound})")
        ax.set_title(model.param_names[i], fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(True, alpha=0.3)
        if i >= p - cols:
            ax.set_xlabel("time (s)", fontsize=8)
    np.atleast_1d(axes).ravel()[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    # Fixed margins: tight_layout over a dozen panels costs a second for the same picture.
    fig.subplots_adjust(left=0.06, right=0.985, bottom=0.07, top=0.91, wspace=0.32, hspace=0.32)
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def lyapunov_figure(logs: dict[str, SimulationLog], title: str, path: str | Path) -> Path:
    """V(t) of each controller, one panel each (their V differ by the parameter term)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(logs), figsize=(5.2 * len(logs), 3.6), dpi=110)
    for ax, (kind, log) in zip(np.atleast_1d(axes), logs.items()):
        k = _every(log)
        ax.plot(log.t[k], log.V[k], color=COLOURS.get(kind), lw=1.4)
        ax.set_title(f"{kind}: $V = {CONTROLLERS[kind].lyapunov_latex}$", fontsize=9)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("V")
        ax.grid(True, alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def sweep_figure(rows: list[dict[str, Any]], controllers: tuple[str, ...], n: int, path: str | Path) -> Path:
    """A sweep's error distribution: for each joint (columns) the RMS and the largest |e| (rows,
    degrees) of the completed runs, one box per controller; the title counts the runs that did not
    complete."""
    plt = pyplot()
    figures = (("rms_error_deg", "RMS error (deg)"), ("max_abs_error_deg", "max |e| (deg)"))
    fig, axes = plt.subplots(len(figures), n, figsize=(3.2 * n, 5.6), dpi=120, squeeze=False)
    done = [r for r in rows if r["status"] == "complete"]
    for i, (key, label) in enumerate(figures):
        for j in range(n):
            ax = axes[i][j]
            data = [[r[f"{key}_{j + 1}"] for r in done if r["controller"] == c] for c in controllers]
            shown = [(c, d) for c, d in zip(controllers, data) if d]
            if shown:
                box = ax.boxplot([d for _, d in shown], patch_artist=True, showfliers=True)
                for patch, (c, _) in zip(box["boxes"], shown):
                    patch.set_facecolor(COLOURS.get(c, "tab:gray"))
                    patch.set_alpha(0.5)
                ax.set_xticks(range(1, len(shown) + 1), [c.replace("_", " ") for c, _ in shown], fontsize=8)
            ax.set_title(f"joint {j + 1}", fontsize=9)
            if j == 0:
                ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    runs = len(rows) // max(len(controllers), 1)
    stopped = {c: sum(r["controller"] == c and r["status"] != "complete" for r in rows) for c in controllers}
    note = ", ".join(f"{c}: {k} did not complete" for c, k in stopped.items() if k)
    fig.suptitle(f"{runs} runs per controller" + (f" ({note})" if note else ""), fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
