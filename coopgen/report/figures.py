"""The figures of one run (matplotlib, the ``plots`` extra): joints against their reference, the
tracking error, the torque with its limits, the parameter estimates by name, V(t), the tool's
path in 3-D against the reference (and a cooperative system's object and every arm's torques)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..plots import pyplot
from .tool import ToolTrack

if TYPE_CHECKING:
    from ..model import Model
    from ..sim import SimulationLog

MAX_POINTS = 4000  # per curve
MAX_PARAMETERS = 12  # panels of the parameter figure: those that moved most


def _every(n: int) -> slice:
    return slice(None, None, max(1, int(np.ceil(n / MAX_POINTS))))


def _scale(model: Model) -> tuple[np.ndarray, list[str]]:
    """Per joint: the factor to display units (deg for a revolute joint, mm for a prismatic one)."""
    revolute = [k == "revolute" for k in model.joint_types]
    return np.where(revolute, 180 / np.pi, 1e3), ["deg" if r else "mm" for r in revolute]


def _grid(plt: Any, count: int, title: str, height: float = 1.5) -> tuple[Any, list[Any]]:
    cols = 2 if count > 3 else 1
    rows = int(np.ceil(count / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(10.0 if cols == 2 else 7.0, height * rows + 0.9),
                             dpi=110, sharex=True, squeeze=False)  # fmt: skip
    flat = list(axes.ravel())
    for ax in flat[count:]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=10)
    return fig, flat[:count]


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def joints_figure(model: Model, log: SimulationLog, title: str, path: Path) -> Path:
    """q_j(t) against q_d,j(t), one panel per joint."""
    plt = pyplot()
    k, (scale, units) = _every(len(log.t)), _scale(model)
    fig, axes = _grid(plt, model.n, title)
    for j, ax in enumerate(axes):
        ax.plot(log.t[k], log.q_des[k, j] * scale[j], "k--", lw=1.0, label="reference")
        ax.plot(log.t[k], log.q[k, j] * scale[j], lw=1.3, label="q")
        ax.set_ylabel(f"{model.joint_names[j]} ({units[j]})", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    for ax in axes[-2:]:
        ax.set_xlabel("time (s)")
    return _save(plt, fig, path)


def error_figure(model: Model, log: SimulationLog, tool: ToolTrack, title: str, path: Path) -> Path:
    """e_j = q_d,j - q_j per joint, and the tool's position (mm) and orientation (deg) error."""
    plt = pyplot()
    k, (scale, units) = _every(len(log.t)), _scale(model)
    fig, axes = _grid(plt, model.n + 2, title)
    for j in range(model.n):
        axes[j].plot(log.t[k], log.e[k, j] * scale[j], lw=1.2)
        axes[j].set_ylabel(f"e {model.joint_names[j]} ({units[j]})", fontsize=8)
    axes[model.n].plot(log.t[k], tool.position_error[k] * 1e3, color="tab:red", lw=1.2)
    axes[model.n].set_ylabel("tool position error (mm)", fontsize=8)
    axes[model.n + 1].plot(log.t[k], np.degrees(tool.angle_error[k]), color="tab:purple", lw=1.2)
    label = "tool orientation error (deg)" if tool.orientation_task else "tool orientation vs q_d's (deg)"
    axes[model.n + 1].set_ylabel(label, fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("time (s)")
    return _save(plt, fig, path)


def torque_figure(
    model: Model, t: np.ndarray, tau: np.ndarray, names: list[str], title: str, path: Path,
    effort: np.ndarray | None = None,
) -> Path:  # fmt: skip
    """The torques per joint, with the effort limits (dashed) where the description has them."""
    plt = pyplot()
    k = _every(len(t))
    fig, axes = _grid(plt, tau.shape[1], title)
    for j, ax in enumerate(axes):
        ax.plot(t[k], tau[k, j], lw=1.2)
        if effort is not None and np.isfinite(effort[j]):
            for sign in (-1, 1):
                ax.axhline(sign * effort[j], color="tab:red", ls="--", lw=0.9)
        ax.set_ylabel(f"{names[j]} (N m)", fontsize=8)
        ax.grid(True, alpha=0.3)
    for ax in axes[-2:]:
        ax.set_xlabel("time (s)")
    return _save(plt, fig, path)


def parameter_figure(
    model: Model, t: np.ndarray, values: np.ndarray, label: str, true: np.ndarray, title: str, path: Path
) -> Path:
    """A parameter-sized signal (pi_hat, or pi0 + u) by parameter name against the plant's true
    value: the MAX_PARAMETERS entries that moved most (relative to their scale)."""
    plt = pyplot()
    moved = np.abs(values - values[:1]).max(axis=0) / np.maximum(np.abs(values).max(axis=0), 1e-12)
    show = [i for i in np.argsort(-moved, kind="stable")[:MAX_PARAMETERS] if moved[i] > 0] or [0]
    fig, axes = _grid(
        plt, len(show), f"{title} ({len(show)} of {values.shape[1]} parameters: those that moved most)"
    )
    k = _every(len(t))
    for ax, i in zip(axes, sorted(show)):
        ax.plot(t[k], values[k, i], lw=1.3, label=label)
        ax.axhline(true[i], color="k", ls=":", lw=1.0, label="plant")
        ax.set_ylabel(model.param_names[i], fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    for ax in axes[-2:]:
        ax.set_xlabel("time (s)")
    return _save(plt, fig, path)


def lyapunov_figure(log: SimulationLog, latex: str, title: str, path: Path) -> Path:
    plt = pyplot()
    k = _every(len(log.t))
    fig, ax = plt.subplots(figsize=(7.0, 3.6), dpi=110)
    ax.plot(log.t[k], log.V[k], lw=1.4)
    ax.set_title(f"{title}: $V = {latex}$", fontsize=9)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("V")
    ax.grid(True, alpha=0.3)
    return _save(plt, fig, path)


def tool_path_figure(tool: ToolTrack, title: str, path: Path) -> Path:
    """The tool's path in 3-D against the reference (mm), and a cooperative system's object."""
    plt = pyplot()
    fig = plt.figure(figsize=(7.0, 6.0), dpi=110)
    ax = fig.add_subplot(projection="3d")
    k = _every(len(tool.p))
    curves = [(tool.p_des, "k--", "tool reference"), (tool.p, "-", "tool")]
    if tool.object_p is not None and tool.object_p_des is not None:
        curves += [(tool.object_p_des, "g--", "object reference"), (tool.object_p, "g-", "object")]
    for points, style, label in curves:
        ax.plot(*(points[k] * 1e3).T, style, lw=1.3, label=label)
    ax.scatter(*(tool.p_des[0] * 1e3), color="k", s=12)
    # Equal scales on the three axes, so that a path looks as it is (a small deviation small).
    every = np.vstack([c[0] for c in curves]) * 1e3
    centre, half = (every.max(axis=0) + every.min(axis=0)) / 2, max(np.ptp(every, axis=0).max() / 2, 1.0)
    for axis, c in zip("xyz", centre):
        getattr(ax, f"set_{axis}lim")(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.savefig(path)
    plt.close(fig)
    return path
