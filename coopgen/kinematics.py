"""Inverse kinematics of the tool point from the generated position and Jacobian.

Damped Newton (Levenberg-Marquardt) from a warm start, or from a fixed grid of seeds when none is
given; among the converged solutions the description's preferred branch wins (elbow-up for the
paper's arm), then the one nearest the seed or the zero pose. Deterministic: no random seeds.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .model import Array, Model

TOLERANCE = 1e-12  # m, residual of an accepted solution
_GRID = (-2.5, -1.2, 0.0, 1.2, 2.5)


def _wrap(q: np.ndarray) -> np.ndarray:
    return (q + np.pi) % (2 * np.pi) - np.pi


def newton(model: Model, p: np.ndarray, q0: np.ndarray, iterations: int = 60) -> tuple[np.ndarray, float]:
    """Levenberg-Marquardt on |tool(q) - p|^2; returns (q, residual norm)."""
    q = q0.astype(float).copy()
    err = p - model.tool_position(q)
    cost = float(err @ err)
    lam = 1e-6
    for _ in range(iterations):
        if cost < TOLERANCE**2:
            break
        J = model.tool_jacobian(q)
        A = J.T @ J
        g = J.T @ err
        step = np.linalg.solve(A + lam * (np.diag(np.diag(A)) + 1e-9 * np.eye(len(q))), g)
        trial = q + step
        e_trial = p - model.tool_position(trial)
        c_trial = float(e_trial @ e_trial)
        if c_trial < cost:
            q, err, cost = trial, e_trial, c_trial
            lam = max(lam / 10, 1e-12)
        else:
            lam *= 10
            if lam > 1e8:
                break
    return q, float(np.sqrt(cost))


def _on_branch(model: Model, q: np.ndarray) -> bool:
    branch = model.meta.get("ik_branch")
    if branch is None:
        return True
    return branch["sign"] * q[branch["joint"]] >= -1e-9


def inverse_kinematics(model: Model, p: Array, q0: Array | None = None) -> Array:
    if q0 is not None:
        q, res = newton(model, p, q0)
        if res < TOLERANCE * 10 and _on_branch(model, q):
            return q
    seeds = [np.array(s) for s in itertools.product(_GRID, repeat=model.n)]
    if q0 is not None:
        seeds.insert(0, q0)
    reference = q0 if q0 is not None else np.zeros(model.n)
    best: tuple[tuple[int, float], np.ndarray] | None = None
    closest = np.inf
    for seed in seeds:
        q, res = newton(model, p, seed)
        closest = min(closest, res)
        if res > TOLERANCE * 10:
            continue
        q = reference + _wrap(q - reference)
        key = (0 if _on_branch(model, q) else 1, float(np.linalg.norm(q - reference)))
        if best is None or key < best[0]:
            best = (key, q)
    if best is None:
        raise ValueError(
            f"p = {p.tolist()}: out of reach of {model.name!r} "
            f"(the nearest tool point found is {closest:.3g} m away)"
        )
    return best[1]
