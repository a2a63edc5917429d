"""The adaptive (Eqs. 11-21) and robust (Eqs. 23-30) control laws, in one sign convention.

Errors (paper-notes): e = q_d - q, e' = q_d' - q', v0 = q_d' + Lambda e, a0 = q_d'' + Lambda e',
sigma = v0 - q' = e' + Lambda e; Lambda, K_D, K_pi are diagonal and given as vectors.

- Adaptive: tau = Y(q, q', v0, a0) pi_hat + K_D sigma, pi_hat' = K_pi^-1 Y^T sigma, optionally
  projected onto a box: a component stops at its bound and resumes when its rate turns inwards.
- Robust: w = Y^T sigma; per parameter (Eq. 30) u_i = rho_i sgn(w_i) if |w_i| > eps_i, else
  rho_i w_i / eps_i; or with one norm bound (Eq. 27) u = ||rho|| w / max(||w||, eps_1);
  tau = Y (pi0 + u) + K_D sigma.

:func:`adaptive_step` and :func:`robust_step` are the reference forms of the C functions
``<p>_adaptive_step`` and ``<p>_robust_step`` (same arguments, same results). The laws themselves
(``*_law``) are written once over a small array namespace, so that the simulator composes the very
same formulas into CasADi graphs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model import as_vector

if TYPE_CHECKING:
    from .model import Model

Array = NDArray[np.float64]


class _Numpy:
    """The operations the laws need, on numpy arrays."""

    where = staticmethod(np.where)
    fabs = staticmethod(np.abs)
    fmax = staticmethod(np.maximum)
    logical_and = staticmethod(np.logical_and)
    logical_or = staticmethod(np.logical_or)

    @staticmethod
    def matmul(a: Any, b: Any) -> Any:
        return a @ b

    @staticmethod
    def transpose(a: Any) -> Any:
        return a.T

    @staticmethod
    def norm(a: Any) -> Any:
        return np.linalg.norm(a)


class _Casadi:
    """The same operations on CasADi SX/MX expressions (column vectors)."""

    where = staticmethod(ca.if_else)
    fabs = staticmethod(ca.fabs)
    fmax = staticmethod(ca.fmax)
    logical_and = staticmethod(ca.logic_and)
    logical_or = staticmethod(ca.logic_or)
    matmul = staticmethod(ca.mtimes)
    norm = staticmethod(ca.norm_2)

    @staticmethod
    def transpose(a: Any) -> Any:
        return a.T


NUMPY = _Numpy()
CASADI = _Casadi()


def tracking_errors(q: Any, qd: Any, q_des: Any, qd_des: Any, qdd_des: Any, lam: Any) -> tuple[Any, ...]:
    """(e, e', v0, a0, sigma) of the common convention."""
    e = q_des - q
    ed = qd_des - qd
    v0 = qd_des + lam * e
    a0 = qdd_des + lam * ed
    sigma = v0 - qd
    return e, ed, v0, a0, sigma


def adaptive_law(
    Y: Any,
    sigma: Any,
    pi_hat: Any,
    kd: Any,
    kpi: Any,
    pi_lo: Any = None,
    pi_hi: Any = None,
    ops: Any = NUMPY,
    sign: float = 1.0,
) -> tuple[Any, Any]:
    """(tau, pi_hat') from the regressor Y = Y(q, q', v0, a0). ``sign = -1`` flips the adaptation
    law (only for showing that the sign matters)."""
    tau = ops.matmul(Y, pi_hat) + kd * sigma
    rate = sign * ops.matmul(ops.transpose(Y), sigma) / kpi
    if pi_lo is not None:
        stop = ops.logical_or(
            ops.logical_and(pi_hat <= pi_lo, rate < 0), ops.logical_and(pi_hat >= pi_hi, rate > 0)
        )
        rate = ops.where(stop, 0 * rate, rate)
    return tau, rate


def robust_law(
    Y: Any,
    sigma: Any,
    pi0: Any,
    rho: Any,
    eps: Any,
    kd: Any,
    norm_bound: bool = False,
    ops: Any = NUMPY,
    sign: float = 1.0,
) -> tuple[Any, Any, Any]:
    """(tau, u, w) from the regressor Y = Y(q, q', v0, a0). ``sign = -1`` flips the robust term.

    Eq. 30 as u_i = rho_i w_i / max(|w_i|, eps_i) is the same function as the two-case form
    (rho_i sgn(w_i) outside the boundary layer, rho_i w_i / eps_i inside) without a division
    by zero at w_i = 0; Eq. 27 likewise with the norms."""
    w = ops.matmul(ops.transpose(Y), sigma)
    if norm_bound:
        u = ops.norm(rho) * w / ops.fmax(ops.norm(w), eps[0])
    else:
        u = rho * w / ops.fmax(ops.fabs(w), eps)
    u = sign * u
    tau = ops.matmul(Y, pi0 + u) + kd * sigma
    return tau, u, w


def _vectors(**vectors: tuple[Any, int]) -> dict[str, Array]:
    return {name: as_vector(value, size, name) for name, (value, size) in vectors.items()}


def adaptive_step(
    model: Model,
    q: ArrayLike,
    qd: ArrayLike,
    q_des: ArrayLike,
    qd_des: ArrayLike,
    qdd_des: ArrayLike,
    pi_hat: ArrayLike,
    lam: ArrayLike,
    kd: ArrayLike,
    kpi: ArrayLike,
    pi_lo: ArrayLike | None = None,
    pi_hi: ArrayLike | None = None,
) -> tuple[Array, Array]:
    """One evaluation of the adaptive controller: (tau, pi_hat'). ``pi_lo`` and ``pi_hi`` (both or
    neither) give the projection box. Inputs are validated like the Model's (ValueError naming the
    argument on a wrong length or a non-finite value)."""
    n, p = model.n, model.n_params
    if (pi_lo is None) != (pi_hi is None):
        raise ValueError("pi_lo, pi_hi: give both bounds of the projection box or neither")
    g = _vectors(
        q=(q, n),
        qd=(qd, n),
        q_des=(q_des, n),
        qd_des=(qd_des, n),
        qdd_des=(qdd_des, n),
        pi_hat=(pi_hat, p),
        lam=(lam, n),
        kd=(kd, n),
        kpi=(kpi, p),
    )
    if np.any(g["kpi"] == 0):
        raise ValueError(f"kpi: K_pi must be invertible, got {g['kpi'].tolist()}")
    lo = hi = None
    if pi_lo is not None:
        lo, hi = as_vector(pi_lo, p, "pi_lo"), as_vector(pi_hi, p, "pi_hi")
    _, _, v0, a0, sigma = tracking_errors(g["q"], g["qd"], g["q_des"], g["qd_des"], g["qdd_des"], g["lam"])
    Y = model.Y(g["q"], g["qd"], v0, a0)
    return adaptive_law(Y, sigma, g["pi_hat"], g["kd"], g["kpi"], lo, hi)


def robust_step(
    model: Model,
    q: ArrayLike,
    qd: ArrayLike,
    q_des: ArrayLike,
    qd_des: ArrayLike,
    qdd_des: ArrayLike,
    pi0: ArrayLike,
    rho: ArrayLike,
    eps: ArrayLike,
    lam: ArrayLike,
    kd: ArrayLike,
    norm_bound: bool = False,
) -> tuple[Array, Array]:
    """One evaluation of the robust controller: (tau, u). ``eps`` has one entry per parameter
    (Eq. 30); with ``norm_bound`` (Eq. 27) only ``eps[0]`` is used."""
    n, p = model.n, model.n_params
    g = _vectors(
        q=(q, n),
        qd=(qd, n),
        q_des=(q_des, n),
        qd_des=(qd_des, n),
        qdd_des=(qdd_des, n),
        pi0=(pi0, p),
        rho=(rho, p),
        eps=(eps, p),
        lam=(lam, n),
        kd=(kd, n),
    )
    if np.any(g["eps"] <= 0):
        raise ValueError(f"eps: the boundary layer must be positive, got {g['eps'].tolist()}")
    if np.any(g["rho"] < 0):
        raise ValueError(f"rho: uncertainty bounds must be non-negative, got {g['rho'].tolist()}")
    _, _, v0, a0, sigma = tracking_errors(g["q"], g["qd"], g["q_des"], g["qd_des"], g["qdd_des"], g["lam"])
    Y = model.Y(g["q"], g["qd"], v0, a0)
    tau, u, _ = robust_law(Y, sigma, g["pi0"], g["rho"], g["eps"], g["kd"], norm_bound)
    return tau, u


def robust_ultimate_bound(
    lam: ArrayLike,
    kd: ArrayLike,
    rho: ArrayLike,
    eps: ArrayLike,
    h_max: float,
    V0: float = 0.0,
    norm_bound: bool = False,
) -> dict[str, Any]:
    """The bound on V and on the tracking errors that the Lyapunov argument of the robust law gives.

    With the plant's true pi and delta = pi0 - pi, |delta_i| <= rho_i, the closed loop is
    H sigma' + C sigma + K_D sigma = -Y (delta + u). Take V = 1/2 sigma^T H sigma + e^T Lambda K_D e
    (Eq. 17 without the parameter term, B = 2 Lambda K_D). As for the adaptive law (Eqs. 18-22,
    H' - 2C skew), V' = -e'^T K_D e' - e^T Lambda K_D Lambda e - w^T (delta + u), w = Y^T sigma.

    Per parameter (Eq. 30): where |w_i| > eps_i, u_i = rho_i sgn(w_i) and
    -w_i (delta_i + u_i) <= rho_i |w_i| - rho_i |w_i| = 0; inside the layer, u_i = rho_i w_i / eps_i
    and -w_i (delta_i + u_i) <= rho_i |w_i| - rho_i w_i^2 / eps_i <= rho_i eps_i / 4 (the maximum,
    at |w_i| = eps_i / 2). So V' <= -W + d with d = sum_i rho_i eps_i / 4 (Eq. 27: the same with
    norms, d = ||rho|| eps_1 / 4) and W = sum_j k_j (e'_j^2 + lambda_j^2 e_j^2).

    W >= c V: with sigma_j = e'_j + lambda_j e_j and any alpha in [0, 1],
    k (e'^2 + lambda^2 e^2) >= k alpha sigma^2 / 2 + k (1 - alpha) lambda^2 e^2, while
    V <= sum_j (h_max sigma_j^2 / 2 + lambda_j k_j e_j^2) with h_max >= the largest eigenvalue of
    H(q) over the states visited. Matching both terms (alpha = lambda h_max / (k + lambda h_max))
    gives c_j = k_j lambda_j / (k_j + lambda_j h_max), c = min_j c_j.

    Hence V' <= -c V + d, so V(t) <= max(V(0), d / c) for all t, and since
    V >= lambda_j k_j e_j^2: |e_j(t)| <= sqrt(max(V(0), d / c) / (lambda_j k_j)). Starting on the
    reference at rest (V(0) = 0) the bound holds from t = 0, not only ultimately."""
    lam, kd, rho = (np.asarray(x, dtype=float) for x in (lam, kd, rho))
    eps = np.broadcast_to(np.asarray(eps, dtype=float), rho.shape)
    if h_max <= 0 or np.any(lam <= 0) or np.any(kd <= 0):
        raise ValueError(
            f"h_max, lam, kd: need positive values, got {h_max!r}, {lam.tolist()}, {kd.tolist()}"
        )
    d = float(np.linalg.norm(rho) * eps[0] / 4) if norm_bound else float(np.sum(rho * eps) / 4)
    c_j = kd * lam / (kd + lam * h_max)
    c = float(c_j.min())
    V_bound = max(float(V0), d / c)
    return {"d": d, "c": c, "V": V_bound, "e": np.sqrt(V_bound / (lam * kd))}
