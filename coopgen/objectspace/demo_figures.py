"""The two-arm demo's figures (matplotlib, the ``plots`` extra): the object's path against the
reference, the position and orientation errors of every law, the internal wrench, every joint's
torque and the adaptive law's parameter estimates."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..plots import COLOURS, STYLES, pyplot
from . import scenario

if TYPE_CHECKING:
    from .model import CellModel
    from .simulate import CellLog

Logs = dict[tuple[str, str], tuple["CellLog", Any]]


def save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    pyplot().close(fig)
    return path


def path_figure(logs: Logs, plant: str, out: Path) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 8.0), dpi=110, sharex=True)
    first = next(log for (law, p), (log, _) in logs.items() if p == plant)
    labels = ("x (m)", "y (m)", "z (m)")
    for k in range(3):
        axes[k].plot(first.t, first.x_des[:, k], "k-", lw=2.5, alpha=0.3, label="reference")
    yaw_des = np.degrees(np.unwrap(2 * np.arctan2(first.x_des[:, 5], first.x_des[:, 6])))
    axes[3].plot(first.t, yaw_des, "k-", lw=2.5, alpha=0.3, label="reference")
    for (law, p), (log, _) in logs.items():
        if p != plant:
            continue
        for k in range(3):
            axes[k].plot(log.t, log.x[:, k], STYLES[law], color=COLOURS[law], label=law)
        yaw = np.degrees(np.unwrap(2 * np.arctan2(log.x[:, 5], log.x[:, 6])))
        axes[3].plot(log.t, yaw, STYLES[law], color=COLOURS[law], label=law)
    for ax, label, span in zip(axes, (*labels, "turn about z (deg)"), (0.05, 0.05, 0.05, 5.0)):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        lo, hi = ax.get_ylim()  # a coordinate the path holds: its round-off is not a motion to show
        if hi - lo < span:
            mid = 0.5 * (lo + hi)
            ax.set_ylim(mid - span / 2, mid + span / 2)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(f"the box's path against the reference ({plant} plant)")
    return save(fig, out / f"path-{plant}.png")


def error_figure(logs: Logs, plant: str, out: Path) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 5.5), dpi=110, sharex=True)
    for (law, p), (log, _) in logs.items():
        if p != plant:
            continue
        axes[0].plot(
            log.t,
            1e3 * np.linalg.norm(log.position_error, axis=1),
            STYLES[law],
            color=COLOURS[law],
            label=law,
        )
        angle = np.degrees(np.linalg.norm(log.orientation_error, axis=1))
        axes[1].plot(log.t, angle, STYLES[law], color=COLOURS[law], label=law)
    axes[0].set_ylabel("|p_d - p| (mm)")
    axes[1].set_ylabel("angle of R_d R^T (deg)")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"tracking errors ({plant} plant)")
    return save(fig, out / f"errors-{plant}.png")


def internal_figure(logs: Logs, out: Path) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 3.6), dpi=110)
    command = np.asarray(scenario.INTERNAL)
    for (law, plant), (log, measured) in logs.items():
        if measured is not None:
            ax.plot(
                log.t[1:],
                measured[1:, 0],
                STYLES[law],
                color=COLOURS[law],
                label=f"{law}, measured ({plant})",
            )
    first = next(iter(logs.values()))[0]
    ax.plot(first.t, np.full(len(first.t), command[0]), "k-", alpha=0.4, lw=2, label="command")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("internal force along the box's x (N)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("internal (squeeze) wrench: command and the welds' reading")
    return save(fig, out / "internal-wrench.png")


def torque_figure(model: CellModel, log: CellLog, label: str, out: Path) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 6.0), dpi=110, sharex=True)
    k = 0
    for ax, arm, size in zip(axes, model.cell.arms, model.arm_sizes):
        for j in range(size):
            ax.plot(log.t, log.tau_arms[:, k + j], label=arm.joints[j].name)
        k += size
        ax.set_ylabel(f"{arm.name} (N m)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4)
    axes[0].set_title(f"every joint's torque ({label})")
    axes[-1].set_xlabel("t (s)")
    return save(fig, out / "joint-torques.png")


def estimate_figure(model: CellModel, log: CellLog, out: Path) -> Path:
    plt = pyplot()
    box = scenario.object_block(model)
    true = model.param_sets["nominal"]
    fig, ax = plt.subplots(figsize=(7.5, 3.8), dpi=110)
    for j in range(box.start, box.stop):
        if abs(true[j]) > 1e-9:
            ax.plot(log.t, log.pi_hat[:, j] / true[j], label=model.param_names[j])
    ax.axhline(1.0, color="k", alpha=0.4)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("estimate / true value")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("the adaptive law's estimates of the box's parameters")
    return save(fig, out / "estimates.png")


def figures(model: CellModel, logs: Logs, out: Path) -> list[Path]:
    plants = sorted({p for _, p in logs})
    paths = [path_figure(logs, p, out) for p in plants] + [error_figure(logs, p, out) for p in plants]
    if any(m is not None for _, m in logs.values()):
        paths.append(internal_figure(logs, out))
    key = ("adaptive", "mujoco") if ("adaptive", "mujoco") in logs else ("adaptive", plants[0])
    if key in logs:
        paths.append(torque_figure(model, logs[key][0], f"adaptive, {key[1]} plant", out))
        paths.append(estimate_figure(model, logs[key][0], out))
    return paths
