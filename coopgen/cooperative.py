"""Per-arm quantities of a cooperative system: each arm's joints and its share of the torque.

The reduced model is driven by tau = sum_i W_i^T P_i, where P_i are arm i's joint torques and
q_i' = W_i q' (``constraint_map``). Any split with that sum gives the same motion of the closed
chain; the one served here has the least sum_i |P_i|^2,

    P = W (W^T W)^-1 tau,   W = [W_1; ...; W_n],

which is equal sharing (P_i = tau / n) when every W_i is the identity (the paper's layout). A
squeeze force s along the contact line (``squeeze_torques``, positive compresses the object) adds
internal torques that the reduced coordinates do not feel.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from .model import Array, Model

RESIDUAL_TOL = 1e-9  # m: a follower's tool point further than this from its contact has no solution
PER_ARM = ("arm_configurations", "constraint_map", "constraint_residual", "squeeze_torques")


def _call(model: Model, name: str, q: np.ndarray) -> np.ndarray:
    """The per-arm maps come from their saved CasADi Functions whatever the model's backend (the
    C sources carry the dynamics only)."""
    cache = model.__dict__.setdefault("_per_arm_functions", {})
    if name not in cache:
        path = model.folder / f"{name}.casadi"
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: run `make generate`")
        cache[name] = ca.Function.load(str(path))
    return np.asarray(cache[name](q), dtype=float)


def printed_regressor(model: Model) -> Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """The paper's appendix Y0(q, q', v0, a0) exactly as printed (``printed_Y.casadi``, written by the
    errata step for "paper"): ``f(q, qd, v, a) -> 3 x 12``, for running a controller on it."""
    path = model.folder / "printed_Y.casadi"
    if not path.exists():
        raise ValueError(f"model {model.name!r}: no printed regressor ({path} is missing)")
    f = ca.Function.load(str(path))

    def Y(q: np.ndarray, qd: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        return np.asarray(f(q, qd, v, a), dtype=float)

    return Y


def arm_sizes(model: Model) -> list[int]:
    return [int(a["n_joints"]) for a in model.meta["cooperative"]["arms"]]


def _split(model: Model, x: np.ndarray) -> list[Array]:
    out, k = [], 0
    for n in arm_sizes(model):
        out.append(np.array(x[k : k + n], dtype=float))
        k += n
    return out


def has_closure_check(model: Model) -> bool:
    """Whether the following arms are solved numerically (and so can fail to close the chain)."""
    return "constraint_residual" in model.meta["functions"]


def check_closure(model: Model, q: Array) -> None:
    """Raise ``ValueError`` where the following arms cannot keep their contacts: there the
    reduced dynamics would be numbers of an open chain, not of this system."""
    residual = _call(model, "constraint_residual", q).ravel()
    if not np.all(np.isfinite(residual)) or np.max(np.abs(residual)) > RESIDUAL_TOL:
        raise ValueError(
            f"q = {q.tolist()}: the following arms cannot keep their contacts (contact residual "
            f"{np.max(np.abs(residual)):.3g} m); q is outside the closed chain's workspace"
        )


def arm_configurations(model: Model, q: Array) -> list[Array]:
    if has_closure_check(model):
        check_closure(model, q)
    return _split(model, _call(model, "arm_configurations", q).ravel())


def constraint_maps(model: Model, q: Array) -> list[Array]:
    """W_i(q) with q_i' = W_i q', one matrix per arm."""
    W = _call(model, "constraint_map", q)
    out, k = [], 0
    for n in arm_sizes(model):
        out.append(W[k : k + n, :])
        k += n
    return out


def distribute(model: Model, q: Array, tau: Array, squeeze: float) -> list[Array]:
    W = _call(model, "constraint_map", q)
    P = W @ np.linalg.solve(W.T @ W, tau)
    if squeeze != 0.0:
        if "squeeze_torques" not in model.meta["functions"]:
            raise ValueError(f"squeeze = {squeeze}: {model.name!r} has no contact line (it needs two grasps)")
        P = P + squeeze * _call(model, "squeeze_torques", q).ravel()
    return _split(model, P)
