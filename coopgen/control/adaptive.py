"""The adaptive law (Eqs. 11-21): tau = Y(q, q', v0, a0) pi_hat + K_D sigma,
pi_hat' = K_pi^-1 Y^T sigma, optionally projected onto a box [pi_lo, pi_hi] (Section VIII: a
component stops at its bound and resumes when its rate turns inwards)."""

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
        Arg("pi_hat", ("p",), "units of pi", "current parameter estimate"),
        Arg("kpi", ("p",), "(units of Y^T sigma) s / (units of pi)", "diagonal of K_pi, each > 0"),
        Arg("pi_lo", ("p",), "units of pi", "lower corner of the projection box, or NULL", nullable=True),
        Arg("pi_hi", ("p",), "units of pi", "upper corner of the projection box, or NULL", nullable=True),
        Arg("pi_hat_dot", ("p",), "units of pi per second", "pi_hat' = K_pi^-1 Y^T sigma, projected"),
    )
}


def adaptive_law(
    Y: Any, sigma: Any, pi_hat: Any, kd: Any, kpi: Any, pi_lo: Any = None, pi_hi: Any = None,
    ops: Any = NUMPY, sign: float = 1.0,
) -> tuple[Any, Any]:  # fmt: skip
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


@dataclass(frozen=True)
class AdaptiveController(Controller):
    """tau = Y pi_hat + K_D sigma, pi_hat' = K_pi^-1 Y^T sigma, optional box [pi_lo, pi_hi]."""

    lam: ArrayLike
    kd: ArrayLike
    kpi: ArrayLike
    pi_hat0: str | ArrayLike
    pi_lo: str | ArrayLike | None = None
    pi_hi: str | ArrayLike | None = None
    sign: float = 1.0  # -1 flips the adaptation law; only to show that its sign matters

    name: ClassVar[str] = "adaptive"
    title: ClassVar[str] = "adaptive (Eqs. 11-21)"
    step_args: ClassVar[dict[str, Arg]] = STEP_ARGS
    step = step_spec(
        "adaptive_step",
        STEP_ARGS,
        ("pi_hat", "lambda", "kd", "kpi", "pi_lo", "pi_hi"),
        ("tau", "pi_hat_dot"),
        "Adaptive law (Eqs. 11-21): tau = Y(q, q', v0, a0) pi_hat + K_D sigma, pi_hat' = K_pi^-1 Y^T sigma.",
    )
    state: ClassVar[Signal] = Signal("pi_hat", "p", "estimate", parameters=True)
    lyapunov_latex: ClassVar[str] = (
        r"\frac{1}{2}\sigma^T H \sigma + e^T \Lambda K_D e + \frac{1}{2}\tilde\pi^T K_\pi \tilde\pi"
    )

    def bind_own(self, model: Model) -> dict[str, Any]:
        kpi = as_vector(self.kpi, model.n_params, "kpi")
        if np.any(kpi <= 0):
            raise InputError(f"kpi: K_pi must be positive definite (every entry > 0), got {kpi.tolist()}")
        if (self.pi_lo is None) != (self.pi_hi is None):
            raise InputError("pi_lo, pi_hi: give both bounds of the projection box or neither")
        own: dict[str, Any] = {"kpi": kpi, "pi_hat0": resolve_parameters(model, self.pi_hat0, "pi_hat0")}
        if self.pi_lo is not None:
            lo = resolve_parameters(model, self.pi_lo, "pi_lo")
            hi = resolve_parameters(model, self.pi_hi, "pi_hi")  # type: ignore[arg-type]
            if np.any(lo > hi):
                k = int(np.argmax(lo > hi))
                raise InputError(
                    f"pi_lo, pi_hi: the box is empty at {model.param_names[k]} ({lo[k]} > {hi[k]})"
                )
            own.update(pi_lo=lo, pi_hi=hi)
        return own

    def initial_state(self) -> Array:
        return np.asarray(self.pi_hat0, dtype=float).copy()

    def law(self, ops: Any, Y: Any, sigma: Any, x: Any) -> ControlOutput:
        tau, rate = adaptive_law(Y, sigma, x, self.kd, self.kpi, self.pi_lo, self.pi_hi, ops, self.sign)
        return ControlOutput(tau, rate, {})

    def project(self, ops: Any, x: Any) -> Any:
        # A bound reached inside a step: RK4's later stages would carry the estimate past it by
        # O(dt); clamping puts it where the projected flow stops it, so the error stays O(dt^2).
        if self.pi_lo is None:
            return x
        return ops.fmin(ops.fmax(x, self.pi_lo), self.pi_hi)

    def own_lyapunov(self, ops: Any, x: Any, plant_pi: Any) -> Any:
        """1/2 (pi_hat - pi)^T K_pi (pi_hat - pi)."""
        d = x - plant_pi
        return 0.5 * ops.matmul(ops.transpose(d), self.kpi * d)

    def effective_parameters(self, signals: dict[str, Array]) -> Array:
        return signals["pi_hat"][-1]

    def c_unsupported(self) -> str | None:
        return (
            None
            if self.sign == 1.0
            else f"sign = {self.sign} (a flipped adaptation law) is only in the Python forms"
        )

    def step_inputs(self, x: Array) -> list[Any]:
        return [x, self.lam, self.kd, self.kpi, self.pi_lo, self.pi_hi]

    def step_outputs(self, out: ControlOutput) -> tuple[Array, ...]:
        return out.tau, out.rate


def adaptive_step(
    model: Model, q: ArrayLike, qd: ArrayLike, q_des: ArrayLike, qd_des: ArrayLike, qdd_des: ArrayLike,
    pi_hat: ArrayLike, lam: ArrayLike, kd: ArrayLike, kpi: ArrayLike,
    pi_lo: ArrayLike | None = None, pi_hi: ArrayLike | None = None,
) -> tuple[Array, Array]:  # fmt: skip
    """One evaluation of the adaptive controller, (tau, pi_hat'): the reference of the C step
    ``<prefix>_adaptive_step`` (same arguments, same results)."""
    ctrl = AdaptiveController(lam, kd, kpi, pi_hat, pi_lo, pi_hi).bind(model)
    tau, rate = ctrl.reference_step(
        model, q, qd, q_des, qd_des, qdd_des, as_vector(pi_hat, model.n_params, "pi_hat")
    )
    return tau, rate
