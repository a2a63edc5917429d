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

from typing import TYPE_CHECKING

import numpy as np

from .errors import NO_CLOSURE, EvaluationError, InputError

if TYPE_CHECKING:
    from .model import Array, Model

RESIDUAL_TOL = 1e-9  # m: a follower's tool point further than this from its contact has no solution


def arm_sizes(model: Model) -> list[int]:
    return model.info.arm_sizes


def _split(model: Model, x: np.ndarray) -> list[Array]:
    out, k = [], 0
    for n in arm_sizes(model):
        out.append(np.array(x[k : k + n], dtype=float))
        k += n
    return out


def has_closure_check(model: Model) -> bool:
    """Whether the following arms are solved numerically (and so can fail to close the chain)."""
    return model.backend.has("constraint_residual")


def closure_residual(model: Model, q: Array) -> float:
    """The largest distance (m) between a following arm's tool point and its contact at ``q``
    (inf where it is not a number)."""
    residual = np.asarray(model.backend.call("constraint_residual", q), dtype=float).ravel()
    return float(np.max(np.abs(residual))) if np.all(np.isfinite(residual)) else float("inf")


def closure_residuals(model: Model, Q: Array) -> Array:
    """:func:`closure_residual` at every row of ``Q`` (m, n), in one CasADi call; inf for a row
    that is not finite."""
    Q = np.asarray(Q, dtype=float).reshape(-1, model.n)
    out = np.full(len(Q), np.inf)
    finite = np.all(np.isfinite(Q), axis=1)
    if np.any(finite):
        f = model.backend.casadi_function("constraint_residual")
        R = np.abs(np.asarray(f.map(int(finite.sum()))(Q[finite].T).full()))
        with np.errstate(invalid="ignore"):
            out[finite] = np.where(np.all(np.isfinite(R), axis=0), np.max(R, axis=0), np.inf)
    return out


def check_closure(model: Model, q: Array, name: str = "q", arg: str = "q") -> None:
    """Raise :class:`EvaluationError` (naming the function ``name`` and its argument ``arg``) where
    the following arms cannot keep their contacts: there the reduced dynamics would be numbers of
    an open chain, not of this system."""
    residual = closure_residual(model, q)
    if not residual <= RESIDUAL_TOL:
        raise EvaluationError(
            f"{name}: {arg} = {np.round(q, 6).tolist()} is outside the closed chain's workspace: a "
            f"following arm cannot keep its contact (contact residual {residual:.3g} m)",
            NO_CLOSURE,
        )


def check_closure_rows(model: Model, q: Array) -> None:
    """:func:`check_closure` for a stack of configurations (N, n), naming the first bad row."""
    residual = model.backend.call_stacked("constraint_residual", len(q), [q], [True]).reshape(len(q), -1)
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(residual) <= RESIDUAL_TOL).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise EvaluationError(
            f"row {k}: q = {q[k].tolist()}: the following arms cannot keep their contacts (contact "
            f"residual {np.max(np.abs(residual[k])):.3g} m); q is outside the closed chain's workspace"
        )


def arm_configurations(model: Model, q: Array) -> list[Array]:
    if has_closure_check(model):
        check_closure(model, q, "arm_configurations")
    return _split(model, model.backend.call("arm_configurations", q).ravel())


def constraint_maps(model: Model, q: Array) -> list[Array]:
    """W_i(q) with q_i' = W_i q', one matrix per arm."""
    W = model.backend.call("constraint_map", q)
    out, k = [], 0
    for n in arm_sizes(model):
        out.append(W[k : k + n, :])
        k += n
    return out


def distribute(model: Model, q: Array, tau: Array, squeeze: float) -> list[Array]:
    W = model.backend.call("constraint_map", q)
    try:
        P = W @ np.linalg.solve(W.T @ W, tau)
    except np.linalg.LinAlgError:  # W loses rank only where the chain is singular
        raise EvaluationError(
            f"distribute: the constraint map W(q) has no full rank at q = {q.tolist()}"
        ) from None
    if squeeze != 0.0:
        if not model.backend.has("squeeze_torques"):
            raise InputError(f"squeeze = {squeeze}: {model.name!r} has no contact line (it needs two grasps)")
        P = P + squeeze * model.backend.call("squeeze_torques", q).ravel()
    return _split(model, P)
