"""Starting gains from the model along a planned reference: a start for tuning, not tuned.

- Lambda = omega I and K_D,i = omega max_t H_ii(q_d(t)): each joint's sigma loop, H_ii sigma_i' =
  -K_D,i sigma_i when the others are still, decays at about omega (``BANDWIDTH``) wherever the
  path goes, and e' = -Lambda e + sigma at omega too.
- Adaptation: with sigma quasi-static, K_D sigma = -Y pi~ and pi~' = -K_pi^-1 Y^T K_D^-1 Y pi~.
  K_pi,j is Y_j^T K_D^-1 Y_j (column j, its largest value along the path), so every parameter has
  the same scale, times one factor that puts the fastest direction of the path's mean
  Y^T K_D^-1 Y at ``ADAPTATION`` omega.
- Robust: rho = ``SPREAD`` |pi0| (the +-30 % box), and boundary layers eps_j of the same scaling,
  sized so that inside them the robust term is ``LAYER_GAIN`` times as stiff as K_D at most.
- dt: the largest of ``STEPS`` at which RK4 sees the stiffest of these loops (the largest
  eigenvalue of H^-1 (K_D + Y diag(rho / eps) Y^T) along the path) at ``RATE_DT`` or less.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..tasks.reference import JointReference

if TYPE_CHECKING:
    from ..model import Model

Array = NDArray[np.float64]
BANDWIDTH = 50.0  # rad/s
ADAPTATION = 0.5  # the fastest adaptation rate, as a fraction of the bandwidth
LAYER_GAIN = 5.0
SPREAD = 0.3  # the uncertainty the defaults assume: +-30 % of each nominal parameter
STEPS = (1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 2e-5, 1e-5)  # s
RATE_DT = 0.35  # largest rate times dt
SAMPLES = 60  # points of the path where H and Y are evaluated


@dataclass(frozen=True)
class Gains:
    lam: list[float]
    kd: list[float]
    kpi: list[float]
    rho: list[float]
    eps: list[float]
    dt: float
    rate: float  # 1/s: the stiffest loop's rate that chose dt


def rounded(x: Array | float, digits: int = 4) -> list[float] | float:
    """Gains as a person writes them: four significant digits."""
    if np.ndim(x) == 0:
        return float(f"{float(x):.{digits}g}")
    return [float(f"{v:.{digits}g}") for v in np.asarray(x, dtype=float)]


def along(model: Model, ref: JointReference, pi0: Array) -> tuple[Array, Array]:
    """H (K, n, n) and Y(q_d, q_d', q_d', q_d'') (K, n, p) at SAMPLES points of the reference."""
    n, p = model.n, model.n_params
    idx = np.unique(np.linspace(0, len(ref.t) - 1, SAMPLES).astype(int))
    K = len(idx)
    q, qd, qdd = ref.q[idx].T, ref.qd[idx].T, ref.qdd[idx].T
    H = np.asarray(model.backend.casadi_function("H").map(K)(q, pi0).full())
    Y = np.asarray(model.backend.casadi_function("Y").map(K)(q, qd, qd, qdd).full())
    return H.reshape(n, K, n).transpose(1, 0, 2), Y.reshape(n, K, p).transpose(1, 0, 2)


def default_gains(model: Model, ref: JointReference, pi0: Array) -> Gains:
    H, Y = along(model, ref, pi0)
    n = model.n
    lam = np.full(n, BANDWIDTH)
    kd = BANDWIDTH * np.einsum("kii->ki", H).max(axis=0)
    YtY = np.einsum("kij,i,kil->kjl", Y, 1 / kd, Y)  # Y^T K_D^-1 Y per sample
    scale = np.einsum("kjj->kj", YtY).max(axis=0)
    scale = np.maximum(scale, 1e-9 * scale.max()) if scale.max() > 0 else np.ones(model.n_params)
    normalised = YtY.mean(axis=0) / np.sqrt(np.outer(scale, scale))
    top = max(float(np.linalg.eigvalsh(normalised).max()), 1e-12)
    kpi = scale * top / (ADAPTATION * BANDWIDTH)
    rho = SPREAD * np.abs(pi0)
    eps = np.maximum(rho * scale * top / LAYER_GAIN, 1e-12)
    rate = _stiffest(H, Y, kd, rho / eps)
    rate = max(rate, ADAPTATION * BANDWIDTH)
    dt = next((s for s in STEPS if rate * s <= RATE_DT), STEPS[-1])
    return Gains(
        lam=rounded(lam), kd=rounded(kd), kpi=rounded(kpi), rho=rounded(rho), eps=rounded(eps),
        dt=dt, rate=float(rate),
    )  # fmt: skip


def _stiffest(H: Array, Y: Array, kd: Array, layer: Array) -> float:
    """The largest |eigenvalue| of H^-1 (K_D + Y diag(layer) Y^T) over the samples."""
    stiff = np.diag(kd)[None] + np.einsum("kij,j,klj->kil", Y, layer, Y)
    return float(np.abs(np.linalg.eigvals(np.linalg.solve(H, stiff))).max())
