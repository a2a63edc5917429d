"""The computed-torque baseline with fixed parameters: tau = Y(q, q', v0, a0) pi0 + K_D sigma, no
adaptation and no robust term. It is the Slotine-Li law with pi_hat frozen at pi0, so any
difference from the adaptive and robust runs is what adaptation and robustness buy."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..contract import Arg
from .base import Array, Controller, ControlOutput, resolve_parameters, step_spec

if TYPE_CHECKING:
    from ..model import Model

STEP_ARGS = {"pi0": Arg("pi0", ("p",), "units of pi", "the fixed model parameters")}


@dataclass(frozen=True)
class ComputedTorqueController(Controller):
    """tau = Y pi0 + K_D sigma with fixed pi0."""

    lam: ArrayLike
    kd: ArrayLike
    pi0: str | ArrayLike

    name: ClassVar[str] = "computed_torque"
    title: ClassVar[str] = "computed torque, fixed parameters"
    step_args: ClassVar[dict[str, Arg]] = STEP_ARGS
    step = step_spec(
        "computed_torque_step",
        STEP_ARGS,
        ("pi0", "lambda", "kd"),
        ("tau",),
        "Computed-torque baseline: tau = Y(q, q', v0, a0) pi0 + K_D sigma, pi0 fixed.",
    )

    def bind_own(self, model: Model) -> dict[str, Any]:
        return {"pi0": resolve_parameters(model, self.pi0, "pi0")}

    def law(self, ops: Any, Y: Any, sigma: Any, x: Any) -> ControlOutput:
        return ControlOutput(ops.matmul(Y, self.pi0) + self.kd * sigma, None, {})

    def effective_parameters(self, signals: dict[str, Array]) -> Array:
        return np.asarray(self.pi0)

    def step_inputs(self, x: Array) -> list[Any]:
        return [self.pi0, self.lam, self.kd]

    def step_outputs(self, out: ControlOutput) -> tuple[Array, ...]:
        return (out.tau,)
