"""Inverse kinematics of a tool point over plain callables, shared by the runtime (``Model.ik``)
and the derivation (the nominal poses of a cooperative system's arms).

Damped Newton (Levenberg-Marquardt) from a warm start, or from a fixed grid of seeds when none is
given; among the converged solutions the preferred branch wins (elbow-up for the paper's arm), then
the one nearest the seed or the zero pose. Deterministic: no random seeds. When the kinematics take
stacks (``PointKinematics.batched``), the seeds run side by side, each with its own damping, one
stacked call per iteration for all of them.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
TOLERANCE = 1e-12  # m, residual of an accepted solution
SEED_GRID = (-2.5, -1.2, 0.0, 1.2, 2.5)  # rad, per joint
MAX_SEED_GRID_JOINTS = 4  # 5^4 seeds; longer chains start from the given guess and a few poses
START_LIMIT = 100.0  # |q0_i| beyond this is no starting guess (rad or m)


@dataclass(frozen=True)
class Branch:
    """The preferred solution branch: ``sign * q[joint] >= 0``."""

    joint: int
    sign: int


@dataclass(frozen=True)
class PointKinematics:
    """What the IK needs of a chain: n, and the tool point and its 3 x n Jacobian as callables."""

    n: int
    position: Callable[[Array], Array]
    jacobian: Callable[[Array], Array]
    name: str = "the arm"
    branch: Branch | None = None
    revolute: tuple[bool, ...] | None = None  # which joints are angles (wrapped); None: all
    batched: bool = False  # position and jacobian also take stacks (N, n) -> (N, 3), (N, 3, n)


def newton(kin: PointKinematics, p: Array, q0: Array, iterations: int = 60) -> tuple[Array, float]:
    """Levenberg-Marquardt on |tool(q) - p|^2; returns (q, residual norm)."""
    q = q0.astype(float).copy()
    err = p - kin.position(q)
    cost = float(err @ err)
    lam = 1e-6
    for _ in range(iterations):
        if cost < TOLERANCE**2:
            break
        J = kin.jacobian(q)
        A = J.T @ J
        g = J.T @ err
        step = np.linalg.solve(A + lam * (np.diag(np.diag(A)) + 1e-9 * np.eye(len(q))), g)
        trial = q + step
        e_trial = p - kin.position(trial)
        c_trial = float(e_trial @ e_trial)
        if c_trial < cost:
            q, err, cost = trial, e_trial, c_trial
            lam = max(lam / 10, 1e-12)
        else:
            lam *= 10
            if lam > 1e8:
                break
    return q, float(np.sqrt(cost))


def newton_many(kin: PointKinematics, p: Array, seeds: Array, iterations: int = 60) -> tuple[Array, Array]:
    """:func:`newton` from every row of ``seeds`` (S, n) at once, with stacked calls of the
    kinematics: each row takes the steps :func:`newton` would take from it. Returns (q, residual
    norms), (S, n) and (S,)."""
    q = seeds.astype(float).copy()
    err = p - kin.position(q)
    cost = np.einsum("ij,ij->i", err, err)
    lam = np.full(len(q), 1e-6)
    active = np.ones(len(q), dtype=bool)
    eye = 1e-9 * np.eye(q.shape[1])
    for _ in range(iterations):
        active &= cost >= TOLERANCE**2
        if not active.any():
            break
        J = kin.jacobian(q)
        A = np.einsum("kij,kil->kjl", J, J)
        g = np.einsum("kij,ki->kj", J, err)
        diag = np.einsum("kii->ki", A)
        damped = A + lam[:, None, None] * (diag[:, :, None] * np.eye(q.shape[1]) + eye)
        trial = q + np.linalg.solve(damped, g[:, :, None])[:, :, 0]
        e_trial = p - kin.position(trial)
        c_trial = np.einsum("ij,ij->i", e_trial, e_trial)
        better = active & (c_trial < cost)
        q[better], err[better], cost[better] = trial[better], e_trial[better], c_trial[better]
        lam = np.where(better, np.maximum(lam / 10, 1e-12), np.where(active, lam * 10, lam))
        active &= lam <= 1e8
    return q, np.sqrt(cost)


def _wrap(q: Array) -> Array:
    return (q + np.pi) % (2 * np.pi) - np.pi


def _on_branch(kin: PointKinematics, q: Array) -> bool:
    b = kin.branch
    return b is None or b.sign * q[b.joint] >= -1e-9


def _seeds(n: int) -> list[Array]:
    if n <= MAX_SEED_GRID_JOINTS:
        return [np.array(s) for s in itertools.product(SEED_GRID, repeat=n)]
    return [np.full(n, x) for x in SEED_GRID]


def solve_ik(kin: PointKinematics, p: Array, q0: Array | None = None) -> Array:
    """Joint positions that put the tool point at ``p``; ``ValueError`` when it is out of reach."""
    if q0 is not None:
        if not np.all(np.abs(q0) <= START_LIMIT):
            raise ValueError(
                f"q0 = {q0.tolist()}: a starting guess must lie within +-{START_LIMIT:g} per joint"
            )
        q, res = newton(kin, p, q0)
        if res < TOLERANCE * 10 and _on_branch(kin, q):
            return q
    seeds = _seeds(kin.n)
    if q0 is not None:
        seeds.insert(0, q0)
    reference = q0 if q0 is not None else np.zeros(kin.n)
    best: tuple[tuple[int, float], Array] | None = None
    closest = np.inf
    if kin.batched:
        solved = zip(*newton_many(kin, p, np.array(seeds)))
    else:
        solved = (newton(kin, p, seed) for seed in seeds)
    for q, res in solved:
        closest = min(closest, res)
        if res > TOLERANCE * 10:
            continue
        turns = np.ones(kin.n, bool) if kin.revolute is None else np.array(kin.revolute, bool)
        q = np.where(turns, reference + _wrap(q - reference), q)
        key = (0 if _on_branch(kin, q) else 1, float(np.linalg.norm(q - reference)))
        if best is None or key < best[0]:
            best = (key, q)
    if best is None:
        raise ValueError(
            f"p = {p.tolist()}: out of reach of {kin.name} "
            f"(the nearest tool point found is {closest:.3g} m away)"
        )
    return best[1]
