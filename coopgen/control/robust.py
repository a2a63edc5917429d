"""The robust law (Eqs. 23-30) in the common sign convention: w = Y^T sigma; per parameter
(Eq. 30) u_i = rho_i sgn(w_i) if |w_i| > eps_i, else rho_i w_i / eps_i; or with one norm bound
(Eq. 27) u = ||rho|| w / max(||w||, eps_1); tau = Y (pi0 + u) + K_D sigma."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import as_vector
from ..contract import Arg
from ..errors import InputError
from .base import Array, Controller, ControlOutput, Signal, resolve_parameters, step_spec
from .ops import NUMPY

if TYPE_CHECKING:
    from ..model import Model

STEP_ARGS = {
    a.name: a
    for a in (
        Arg("pi0", ("p",), "units of pi", "nominal parameters"),
        Arg("rho", ("p",), "units of pi", "bounds |pi - pi0| <= rho, each >= 0"),
        Arg("eps", ("p",), "units of Y^T sigma", "boundary-layer widths, each > 0 (norm_bound uses eps[0])"),
        Arg("norm_bound", (), "", "0: per-parameter law (Eq. 30); nonzero: norm bound (Eq. 27)", flag=True),
        Arg("u", ("p",), "units of pi", "robust correction (pi0 + u is used); may be NULL", nullable=True),
    )
}  # fmt: skip


def robust_law(
    Y: Any, sigma: Any, pi0: Any, rho: Any, eps: Any, kd: Any, norm_bound: bool = False,
    ops: Any = NUMPY, sign: float = 1.0,
) -> tuple[Any, Any, Any]:  # fmt: skip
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


@dataclass(frozen=True)
class RobustController(Controller):
    """tau = Y (pi0 + u) + K_D sigma with u of Eq. 30 (per parameter) or Eq. 27 (norm bound)."""

    lam: ArrayLike
    kd: ArrayLike
    pi0: str | ArrayLike
    rho: str | ArrayLike
    eps: float | ArrayLike
    norm_bound: bool = False
    sign: float = 1.0  # -1 flips the robust term u; only to show that its sign matters

    name: ClassVar[str] = "robust"
    title: ClassVar[str] = "robust (Eqs. 23-30)"
    step_args: ClassVar[dict[str, Arg]] = STEP_ARGS
    step = step_spec(
        "robust_step",
        STEP_ARGS,
        ("pi0", "rho", "eps", "lambda", "kd", "norm_bound"),
        ("tau", "u"),
        "Robust law (Eqs. 23-30): w = Y^T sigma, u from w, tau = Y(q, q', v0, a0) (pi0 + u) + K_D sigma.",
    )
    signals: ClassVar[tuple[Signal, ...]] = (
        Signal("w", "p", "w = Y^T sigma", parameters=True),
        Signal("u", "p", "robust correction u", parameters=True),
    )

    def bind_own(self, model: Model) -> dict[str, Any]:
        p = model.n_params
        pi0 = resolve_parameters(model, self.pi0, "pi0")
        rho = resolve_parameters(model, self.rho, "rho")
        eps_in = np.asarray(self.eps, dtype=float)
        eps = np.full(p, float(eps_in)) if eps_in.size == 1 else as_vector(eps_in, p, "eps")
        if not np.all(np.isfinite(eps)) or np.any(eps <= 0):
            raise InputError(f"eps: the boundary layer must be positive, got {eps.tolist()}")
        if np.any(rho < 0):
            raise InputError(f"rho: uncertainty bounds must be non-negative, got {rho.tolist()}")
        return {"pi0": pi0, "rho": rho, "eps": eps, "norm_bound": bool(self.norm_bound)}

    def law(self, ops: Any, Y: Any, sigma: Any, x: Any) -> ControlOutput:
        tau, u, w = robust_law(
            Y, sigma, self.pi0, self.rho, self.eps, self.kd, self.norm_bound, ops, self.sign
        )
        return ControlOutput(tau, None, {"w": w, "u": u})

    def effective_parameters(self, signals: dict[str, Array]) -> Array:
        return np.asarray(self.pi0) + signals["u"][-1]

    def c_unsupported(self) -> str | None:
        return (
            None
            if self.sign == 1.0
            else f"sign = {self.sign} (a flipped robust term) is only in the Python forms"
        )

    def step_inputs(self, x: Array) -> list[Any]:
        return [self.pi0, self.rho, self.eps, self.lam, self.kd, self.norm_bound]

    def step_outputs(self, out: ControlOutput) -> tuple[Array, ...]:
        return out.tau, out.signals["u"]


def robust_step(
    model: Model, q: ArrayLike, qd: ArrayLike, q_des: ArrayLike, qd_des: ArrayLike, qdd_des: ArrayLike,
    pi0: ArrayLike, rho: ArrayLike, eps: ArrayLike, lam: ArrayLike, kd: ArrayLike, norm_bound: bool = False,
) -> tuple[Array, Array]:  # fmt: skip
    """One evaluation of the robust controller, (tau, u): the reference of the C step
    ``<prefix>_robust_step``. ``eps`` has one entry per parameter (Eq. 30); with ``norm_bound``
    (Eq. 27) only ``eps[0]`` is used."""
    ctrl = RobustController(lam, kd, pi0, rho, as_vector(eps, model.n_params, "eps"), norm_bound).bind(model)
    tau, u = ctrl.reference_step(model, q, qd, q_des, qd_des, qdd_des)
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
