"""What every controller is: one class that owns its gains and their validation, its own state (if
it has one), its law, its Lyapunov function, the signals it logs and its C step.

Errors (paper-notes): e = q_d - q, e' = q_d' - q', v0 = q_d' + Lambda e, a0 = q_d'' + Lambda e',
sigma = v0 - q' = e' + Lambda e; Lambda, K_D and the other gains are diagonal, given as vectors.

A controller is configured with numbers or parameter-set names (``pi0 = "table3"``);
:meth:`Controller.bind` checks it against a model and returns a copy holding only numbers, which is
what the engines use. The law is written once over an array namespace (``ops``: numpy or CasADi),
so the plain Python loop and the composed CasADi graph run the very same formulas, and the C step
(``step``, rendered from the controller's template block) is tested equal to ``reference_step``.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import as_vector
from ..contract import ARGS, RUN_ARGS, RUN_INPUTS, RUN_OUTPUTS, RUN_RESULTS, Arg, FunctionSpec
from ..errors import InputError
from .ops import NUMPY

if TYPE_CHECKING:
    from ..model import Model

Array = NDArray[np.float64]
Reference = tuple[Any, Any, Any]  # (q_d, q_d', q_d'') at one instant
Regressor = Callable[[Any, Any, Any, Any], Any]  # (q, qd, v, a) -> Y, numpy or CasADi
REFERENCE_INPUTS = ("q", "qd", "q_des", "qd_des", "qdd_des")


@dataclass(frozen=True)
class Signal:
    """A logged quantity of a controller: its name in the log, its length ("n" or "p"), and what a
    plot calls it. ``parameters``: one entry per model parameter (plots label them by name)."""

    name: str
    size: str
    label: str
    parameters: bool = False


@dataclass(frozen=True)
class ControlOutput:
    tau: Any  # the joint torque
    rate: Any  # d/dt of the controller's state (None when it has none)
    signals: dict[str, Any]  # the values of the controller's ``signals`` at this instant


def tracking_errors(q: Any, qd: Any, q_des: Any, qd_des: Any, qdd_des: Any, lam: Any) -> tuple[Any, ...]:
    """(e, e', v0, a0, sigma) of the common convention."""
    e = q_des - q
    ed = qd_des - qd
    v0 = qd_des + lam * e
    a0 = qdd_des + lam * ed
    sigma = v0 - qd
    return e, ed, v0, a0, sigma


def resolve_parameters(model: Model, value: str | ArrayLike, name: str) -> Array:
    """A parameter vector from a set name (``"table2"``) or numbers."""
    if isinstance(value, str):
        if value not in model.param_sets:
            raise InputError(
                f"{name}: no parameter set {value!r}; {model.name!r} has {sorted(model.param_sets)}"
            )
        return model.param_sets[value].copy()
    return as_vector(value, model.n_params, name)


def step_spec(
    name: str, own: dict[str, Arg], inputs: tuple[str, ...], outputs: tuple[str, ...], summary: str
) -> FunctionSpec:
    """A controller's C step, ``<prefix>_<name>(q, qd, q_des, qd_des, qdd_des, <inputs>, <outputs>)``."""
    missing = [a for a in inputs + outputs if a not in own and a not in ARGS]
    if missing:
        raise ValueError(f"step {name}: arguments {missing} are declared nowhere")
    return FunctionSpec(name, name, REFERENCE_INPUTS + inputs, outputs, summary)


def log_arguments(cls: type[Controller], table: dict[str, Arg]) -> list[str]:
    """A whole-run simulator's log of the law's state and signals: adds ``log_<name>`` to
    ``table`` for each (and marks the state's input as its value at t = 0); returns their names.
    Shared by the joint-space and the object-space simulators."""
    logs = []
    logged = ([cls.state] if cls.state is not None else []) + list(cls.signals)
    for sig in logged:
        if sig is cls.state:
            arg = table[sig.name]
            table[sig.name] = dataclasses.replace(arg, doc=f"{arg.doc}, at t = 0")
        unit = table[sig.name].unit if sig.name in table else ""
        log = Arg(f"log_{sig.name}", ("rows", sig.size), unit, f"{sig.label} at the logged steps")
        table[log.name] = log
        logs.append(log.name)
    return logs


def simulation_spec(cls: type[Controller]) -> tuple[FunctionSpec, dict[str, Arg]]:
    """A controller's whole-run simulator in C, ``<prefix>_simulate_<name>``, and its argument
    table: the initial state, the step's own inputs (its state's as the value at t = 0), the run's
    inputs (coopgen.contract.RUN_ARGS), then the log: the run's, the state's and each signal's."""
    table = ARGS | RUN_ARGS | cls.step_args
    own = cls.step.inputs[len(REFERENCE_INPUTS) :]
    logs = log_arguments(cls, table)
    spec = FunctionSpec(
        f"simulate_{cls.name}",
        f"simulate_{cls.name}",
        ("q0", "qd0", *own, *RUN_INPUTS),
        (*RUN_OUTPUTS, *logs, *RUN_RESULTS),
        f"A whole run of the {cls.title} law: RK4 of the plant with the controller, the disturbances "
        "and the sampled control of coopgen.sim.simulate, logged at every decimation-th step.",
    )
    return spec, table


class Controller(ABC):
    """The interface the engines, the command line, the plots and the C emitter go through."""

    name: ClassVar[str]  # "adaptive": the CLI's and the log's name
    title: ClassVar[str]  # a line for reports
    step: ClassVar[FunctionSpec]  # the C step, <prefix>_<step.c_name>
    step_args: ClassVar[dict[str, Arg]]  # the step's arguments that coopgen.contract does not have
    state: ClassVar[Signal | None] = None  # the integrated state, logged under its name
    signals: ClassVar[tuple[Signal, ...]] = ()  # other logged outputs of the law
    lyapunov_latex: ClassVar[str] = r"\frac{1}{2}\sigma^T H \sigma + e^T \Lambda K_D e"

    simulation: ClassVar[FunctionSpec]  # the whole-run simulator, <prefix>_simulate_<name>
    simulation_args: ClassVar[dict[str, Arg]]  # every argument of the simulator

    lam: Any
    kd: Any

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # a concrete law: its simulator follows from its step (a wrapper's step is a property)
        if isinstance(cls.__dict__.get("step"), FunctionSpec):
            cls.simulation, cls.simulation_args = simulation_spec(cls)

    # --- configuration -------------------------------------------------------------------------
    def bind(self, model: Model) -> Controller:
        """A copy with every gain checked against ``model`` and given as numbers."""
        n = model.n
        lam, kd = as_vector(self.lam, n, "lam"), as_vector(self.kd, n, "kd")
        return dataclasses.replace(self, lam=lam, kd=kd, **self.bind_own(model))  # type: ignore[call-overload]

    @abstractmethod
    def bind_own(self, model: Model) -> dict[str, Any]:
        """The controller's own fields, checked and as numbers."""

    def initial_state(self) -> Array:
        """x(0) of the controller's state (length 0 when it has none)."""
        return np.zeros(0)

    # --- the law -------------------------------------------------------------------------------
    @abstractmethod
    def law(self, ops: Any, Y: Any, sigma: Any, x: Any) -> ControlOutput:
        """tau, x' and the signals from the regressor Y = Y(q, q', v0, a0), sigma and the state."""

    def control(
        self, ops: Any, regressor: Regressor, q: Any, qd: Any, ref: Reference, x: Any
    ) -> ControlOutput:
        """The law at one state and reference sample."""
        _, _, v0, a0, sigma = tracking_errors(q, qd, ref[0], ref[1], ref[2], self.lam)
        return self.law(ops, regressor(q, qd, v0, a0), sigma, x)

    def project(self, ops: Any, x: Any) -> Any:
        """The state after an integration step, put back where the law's own flow keeps it."""
        return x

    def lyapunov(self, ops: Any, H: Any, q: Any, qd: Any, ref: Reference, x: Any, plant_pi: Any) -> Any:
        """V = 1/2 sigma^T H sigma + e^T Lambda K_D e (+ the controller's own term)."""
        e, _, _, _, sigma = tracking_errors(q, qd, ref[0], ref[1], ref[2], self.lam)
        tr = ops.transpose
        V = 0.5 * ops.matmul(tr(sigma), ops.matmul(H, sigma)) + ops.matmul(tr(e), self.lam * self.kd * e)
        return V + self.own_lyapunov(ops, x, plant_pi)

    def own_lyapunov(self, ops: Any, x: Any, plant_pi: Any) -> Any:
        """The controller's own term of V (its state's; 0 when it has none)."""
        return 0.0

    def effective_parameters(self, signals: dict[str, Array]) -> Array:
        """The parameter vector the law ended a run with (its model of the plant)."""
        raise NotImplementedError

    # --- the C step ----------------------------------------------------------------------------
    def c_unsupported(self) -> str | None:
        """Why the C (its step and its simulator) cannot evaluate this controller, or None."""
        return None

    @abstractmethod
    def step_inputs(self, x: Array) -> list[Any]:
        """The step's inputs after the reference, in ``step.inputs`` order (None for NULL)."""

    def reference_step(
        self, model: Model, q: Any, qd: Any, q_des: Any, qd_des: Any, qdd_des: Any, x: Any = None
    ) -> tuple[Array, ...]:
        """What the C step computes, in numpy from ``model.Y``: (tau, then the step's other outputs)."""
        n = model.n
        args = [as_vector(v, n, k) for v, k in zip((q, qd, q_des, qd_des, qdd_des), REFERENCE_INPUTS)]
        state = (
            self.initial_state()
            if x is None
            else as_vector(x, len(self.initial_state()), self.state.name if self.state else "x")
        )
        out = self.control(NUMPY, model.Y, args[0], args[1], (args[2], args[3], args[4]), state)
        return self.step_outputs(out)

    @abstractmethod
    def step_outputs(self, out: ControlOutput) -> tuple[Array, ...]:
        """The step's outputs from the law's, in ``step.outputs`` order."""
