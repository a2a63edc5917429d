"""PNG figures of simulation logs (matplotlib, the ``plots`` extra; nothing else needs it)."""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .model import Model
    from .simulate import SimulationLog

COLOURS = {"adaptive": "tab:blue", "robust": "tab:red"}
MAX_POINTS = 4000  # per curve: a 3 s run at dt = 1e-4 drawn every 0.75 ms looks the same and saves seconds
STYLES = {"adaptive": "-", "robust": "--"}


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise RuntimeError("plots need matplotlib: pip install 'coopgen[plots]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _every(log: SimulationLog) -> slice:
    return slice(None, None, max(1, int(np.ceil(len(log.t) / MAX_POINTS))))


def error_figure(logs: dict[str, SimulationLog], joint: int, title: str, path: str | FilePath) -> FilePath:
    """Tracking error e_j = q_d,j - q_j (degrees) of every controller in ``logs`` on one axes."""
    plt = _pyplot()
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
    path = FilePath(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def parameter_figure(log: SimulationLog, model: Model, title: str, path: str | FilePath) -> FilePath:
    """pi_hat_i(t) of an adaptive run, one panel per parameter, with the true value (table2) and
    the projection box where the model has table3."""
    plt = _pyplot()
    p = log.pi_hat.shape[1]  # type: ignore[union-attr]
    cols = 4
    rows = int(np.ceil(p / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(11.0, 2.2 * rows + 0.6), dpi=110, sharex=True)
    true = model.param_sets.get("table2")
    upper = model.param_sets.get("table3")
    for i, ax in enumerate(np.atleast_1d(axes).ravel()):
        if i >= p:
            ax.set_visible(False)
            continue
        k = _every(log)
        ax.plot(log.t[k], log.pi_hat[k, i], color=COLOURS["adaptive"], lw=1.4, label="estimate")  # type: ignore[index]
        if true is not None:
            ax.axhline(true[i], color="k", ls=":", lw=1.0, label="true (table2)")
        if upper is not None:
            ax.axhline(upper[i], color="0.5", ls="--", lw=0.8, label="bound (table3)")
        ax.set_title(model.param_names[i], fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(True, alpha=0.3)
        if i >= p - cols:
            ax.set_xlabel("time (s)", fontsize=8)
    np.atleast_1d(axes).ravel()[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    # Fixed margins: tight_layout over a dozen panels costs a second for the same picture.
    fig.subplots_adjust(left=0.06, right=0.985, bottom=0.07, top=0.91, wspace=0.32, hspace=0.32)
    path = FilePath(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def lyapunov_figure(logs: dict[str, SimulationLog], title: str, path: str | FilePath) -> FilePath:
    """V(t) of each controller, one panel each (their V differ by the parameter term)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(logs), figsize=(5.2 * len(logs), 3.6), dpi=110)
    for ax, (kind, log) in zip(np.atleast_1d(axes), logs.items()):
        k = _every(log)
        ax.plot(log.t[k], log.V[k], color=COLOURS.get(kind), lw=1.4)
        label = r"\frac{1}{2}\sigma^T H \sigma + e^T \Lambda K_D e"
        if kind == "adaptive":
            label += r" + \frac{1}{2}\tilde\pi^T K_\pi \tilde\pi"
        ax.set_title(f"{kind}: $V = {label}$", fontsize=9)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("V")
        ax.grid(True, alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = FilePath(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def reproduce_figures(logs: dict[str, dict[str, SimulationLog]], out: FilePath, model: Model) -> list[str]:
    """Figs. 2-7 (one per joint and path), pi_hat(t) and V(t) per path; returns the file names."""
    from .reproduce import FIGURES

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
        names.append(
            lyapunov_figure(
                by_ctrl, f"Lyapunov function, {path} ({model.name})", out / f"lyapunov_{path}.png"
            ).name
        )
    return names
