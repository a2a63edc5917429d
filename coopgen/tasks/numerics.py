"""Two numerical pieces of the planner: a symbolic LDL^T solve that also gives the determinant (a
tenth of the operations of CasADi's generic det and QR solve on a 6 x 6 matrix), and the quintic
Hermite interpolant that carries a reference planned on coarse knots to the run's fine grid with
its first two derivatives consistent with it."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def ldl_solve(A: Any, B: Any) -> tuple[Any, Any]:
    """(A^-1 B, det A) for a symmetric positive definite CasADi matrix A, by A = L D L^T."""
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for j in range(n):
        D[j] = A[j, j] - sum(L[j][k] ** 2 * D[k] for k in range(j))
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum(L[i][k] * L[j][k] * D[k] for k in range(j))) / D[j]
    cols = []
    for c in range(B.shape[1]):
        y = [None] * n
        for i in range(n):
            y[i] = B[i, c] - sum(L[i][k] * y[k] for k in range(i))
        x = [None] * n
        for i in reversed(range(n)):
            x[i] = y[i] / D[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))
        cols.append(ca.vertcat(*x))
    det = D[0]
    for d in D[1:]:
        det = det * d
    return (ca.horzcat(*cols) if cols else None), det


def quintic_hermite(knots: Array, q: Array, qd: Array, qdd: Array, t: Array) -> tuple[Array, Array, Array]:
    """The piecewise quintic through (q, q', q'') at ``knots`` (each (K, n)), and its first two
    derivatives, at the times ``t`` (clipped to the knots' span)."""
    t = np.clip(np.asarray(t, dtype=float), knots[0], knots[-1])
    k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    h = (knots[k + 1] - knots[k])[:, None]
    s = ((t - knots[k]) / (knots[k + 1] - knots[k]))[:, None]
    # Coefficients of q(s) = sum c_i s^i on [0, 1] from the end values (derivatives scaled by h).
    p0, v0, a0 = q[k], qd[k] * h, qdd[k] * h**2
    p1, v1, a1 = q[k + 1], qd[k + 1] * h, qdd[k + 1] * h**2
    c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
    c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
    c0, c1, c2 = p0, v0, 0.5 * a0
    pos = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    vel = c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))
    acc = 2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))
    return pos, vel / h, acc / h**2
