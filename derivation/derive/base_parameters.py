"""Base (identifiable) parameters: the combinations of pi that the regressor determines.

Gautier's numerical method: stack Y at random states, take columns greedily in order (earlier
parameters are kept, later dependent ones are folded into them), and write each dependent column
in the kept ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp


def regressor_samples(
    Y: sp.Matrix, args: list[list[sp.Symbol]], count: int = 60, seed: int = 1
) -> np.ndarray:
    f = sp.lambdify(args, Y, "numpy", cse=True)
    rng = np.random.default_rng(seed)
    rows = [
        np.asarray(f(*[rng.uniform(-np.pi, np.pi, len(s)) for s in args]), dtype=float) for _ in range(count)
    ]
    return np.vstack(rows)


@dataclass
class BaseParameters:
    """pi_base = pi[independent] + K^T pi[dependent]: the combinations the regressor identifies."""

    independent: list[int]
    dependent: list[int]
    K: np.ndarray  # Y[:, dependent] = Y[:, independent] @ K
    zero_columns: list[int]

    def expressions(self, names: list[str]) -> list[str]:
        out = []
        for row, i in enumerate(self.independent):
            terms = [names[i]]
            for col, j in enumerate(self.dependent):
                c = self.K[row, col]
                if abs(c) > 1e-12:
                    terms.append(_term(c, names[j]))
            out.append(" + ".join(terms).replace("+ -", "- "))
        return out


def _fmt(c: float) -> str:
    # A short fraction (9/20, 481/225) where the coefficient is one; otherwise decimals, not a
    # rational approximation such as 164628356613/748212015382 that reads as exact and is not.
    r = Fraction(c).limit_denominator(10_000)
    return str(r) if abs(float(r) - c) < 1e-12 * max(1.0, abs(c)) else f"{c:.12g}"


def _term(c: float, name: str) -> str:
    if abs(c - 1) < 1e-12:
        return name
    return f"-{name}" if abs(c + 1) < 1e-12 else f"{_fmt(c)}*{name}"


def base_parameters(samples: np.ndarray, tol: float = 1e-9) -> BaseParameters:
    """Gautier's numerical method: stack Y at random states and find its column space.

    ``samples`` is (rows, p). Columns are taken greedily in order, so earlier parameters are the
    ones kept and later, dependent ones are folded into them.
    """
    p = samples.shape[1]
    scale = np.linalg.norm(samples, axis=0)
    zero = [j for j in range(p) if scale[j] <= tol * max(1.0, scale.max())]
    independent: list[int] = []
    for j in range(p):
        if j in zero:
            continue
        trial = samples[:, independent + [j]]
        if np.linalg.matrix_rank(trial, tol=tol * np.linalg.norm(trial, 2)) > len(independent):
            independent.append(j)
    dependent = [j for j in range(p) if j not in independent]
    Yb = samples[:, independent]
    K, *_ = np.linalg.lstsq(Yb, samples[:, dependent], rcond=None)
    K[np.abs(K) < 1e-12] = 0.0
    return BaseParameters(independent, dependent, K, zero)


def numeric_base_parameters(
    regressor: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    n: int,
    count: int = 60,
    seed: int = 1,
    tol: float = 1e-9,
) -> BaseParameters:
    """The base parameters from a numerical regressor: ``regressor(q, qd, v, a)`` takes (N, n)
    arrays and returns Y at the N states, (N, n, p). The states are the ones
    ``regressor_samples`` draws (same generator, same order), so a regressor equal to the symbolic
    one gives the same result as ``base_parameters(regressor_samples(Y, ...))``, without
    lambdify.

    The stacked samples S are first compressed to the triangular factor R of S = Q R: R has S's
    column norms and singular values for every subset of columns and the same least-squares
    solutions, so the greedy search decides alike, on a p x p matrix instead of (count n) x p."""
    rng = np.random.default_rng(seed)
    draws = np.array([[rng.uniform(-np.pi, np.pi, n) for _ in range(4)] for _ in range(count)])
    Y = np.asarray(regressor(*(draws[:, k, :] for k in range(4))), dtype=float)
    if Y.ndim != 3 or Y.shape[:2] != (count, n):
        raise ValueError(f"the regressor returned shape {Y.shape}, expected ({count}, {n}, p)")
    samples = Y.reshape(count * n, Y.shape[2])
    if samples.shape[0] > samples.shape[1]:
        samples = np.linalg.qr(samples, mode="r")
    return base_parameters(samples, tol)
