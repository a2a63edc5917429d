"""Bad runtime inputs and the one-line message each gets, the same on both backends: the cases of
tests/test_runtime_errors.py and the table "Runtime API" of docs/errors.md.

Each case is a Python expression over a loaded model ``m`` (and the names of :func:`namespace`),
shown as it is in the docs; it must raise ``error`` with a message containing ``fragment``.
``python tests/errors_doc.py`` rewrites the docs from the cases.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import coopgen
from coopgen.errors import EvaluationError, InputError
from coopgen.paper.scenario import paper_controller
from coopgen.sim import Disturbances, simulate
from coopgen.systems import shipped_root
from coopgen.tasks import LinePath, TrajectoryError

BACKENDS = ("casadi", "c")


@dataclass(frozen=True)
class Case:
    id: str
    system: str
    call: str  # a Python expression over m and namespace()
    error: type[ValueError]
    fragment: str


def arm(id: str, call: str, error: type[ValueError], fragment: str) -> Case:
    return Case(id, "paper-arm", call, error, fragment)


def facing(id: str, call: str, error: type[ValueError], fragment: str) -> Case:
    return Case(id, "facing", call, error, fragment)


CLOSURE = "outside the closed chain's workspace: a following arm cannot keep its contact"
NOT_PD = "H(q) is not positive definite for these parameters"
CASES: list[Case] = [
    # shapes and types: refused before any backend sees them
    arm("q-too-short", "m.H([0.1, 0.2])", InputError, "q: expected shape (3,), got (2,)"),
    arm("q-matrix", "m.G(np.zeros((3, 4)))", InputError, "q: expected shape (3,) or a stack (N, 3), got"),
    arm("q-nested-too-deep", "m.H([[[0.1, 0.2, 0.3]]])", InputError, "got (1, 1, 3)"),
    arm("q-ragged", "m.H([0.1, [0.2], 0.3])", InputError, "q: expected 3 numbers"),
    arm("q-strings", "m.H(['0.1', '0.2', '0.3'])", InputError, "q: expected 3 numbers, got ['0.1'"),
    arm("q-booleans", "m.H([True, False, True])", InputError, "q: expected 3 numbers"),
    arm("q-complex", "m.H([1j, 0, 0])", InputError, "q: expected 3 numbers"),
    arm("q-none", "m.tool_position(None)", InputError, "q: expected 3 numbers, got None"),
    arm("q-dict", "m.H({'q1': 0.1})", InputError, "q: expected 3 numbers"),
    arm("q-int-overflow", "m.H([10**400, 0, 0])", InputError, "q: expected 3 numbers"),
    arm("q-nan", "m.H([0.1, nan, 0.3])", InputError, "q: contains a non-finite value"),
    arm("qd-inf", "m.C(q, [0, inf, 0])", InputError, "qd: contains a non-finite value"),
    arm("pi-too-short", "m.H(q, [1.0, 2.0])", InputError, "pi: expected shape (8,), got (2,)"),
    arm("tau-matrix", "m.forward_dynamics(q, qd, np.ones((3, 2)))", InputError, "tau: expected shape (3,)"),
    arm("Y-a-string", "m.Y(q, qd, qd, 'zero')", InputError, "a: expected 3 numbers, got 'zero'"),
    # valid numbers without an answer
    arm("H-huge-pi", "m.H(q, np.full(8, 1e308))", EvaluationError, "H: the result is not finite at q in"),
    arm(
        "C-huge-rates-and-pi",
        "m.C(q, np.full(3, 1e300), np.full(8, 1e300))",
        EvaluationError,
        "C: the result is not finite",
    ),
    arm("G-huge-pi", "m.G(q, np.full(8, -1e308))", EvaluationError, "G: the result is not finite"),
    arm("Y-huge-rates", "m.Y(q, np.full(3, 1e160), np.full(3, 1e160), qd)", EvaluationError, "Y: the result"),
    arm(
        "inverse-dynamics-huge-rates",
        "m.inverse_dynamics(q, np.full(3, 1e160), qd)",
        EvaluationError,
        "inverse_dynamics: the result is not finite",
    ),
    arm(
        "forward-dynamics-huge-rates",
        "m.forward_dynamics(q, np.full(3, 1e160), qd)",
        EvaluationError,
        "forward_dynamics: the result is not finite",
    ),
    arm("forward-dynamics-zero-pi", "m.forward_dynamics(q, qd, qd, np.zeros(8))", EvaluationError, NOT_PD),
    arm("forward-dynamics-negative-pi", "m.forward_dynamics(q, qd, qd, -nominal)", EvaluationError, NOT_PD),
    arm(
        "jdot-huge-rates",
        "m.tool_jdot_qd(q, np.full(3, 1e160))",
        EvaluationError,
        "tool_jdot_qd: the result is not finite",
    ),
    # inverse kinematics
    arm("ik-out-of-reach", "m.ik([2.0, 0.0, 0.3])", InputError, "out of reach of 'paper-arm'"),
    arm("ik-far-away", "m.ik([1e300, 0.0, 0.0])", InputError, "out of reach of 'paper-arm'"),
    arm("ik-start-too-far", "m.ik([0.4, 0.0, 0.3], q0=[1e16] * 3)", InputError, "a starting guess must lie"),
    arm("ik-p-nan", "m.ik([nan, 0.0, 0.3])", InputError, "p: contains a non-finite value"),
    # controllers and the per-arm API
    arm(
        "step-not-a-controller",
        "m.controller_step('adaptive', q, qd, q, qd, qd)",
        InputError,
        "ctrl: expected",
    ),
    arm(
        "step-state-too-short",
        "m.controller_step(ctrl, q, qd, q, qd, qd, x=[1.0])",
        InputError,
        "x: expected",
    ),
    arm(
        "step-huge-rates",
        "m.controller_step(ctrl, q, np.full(3, 1e160), q, np.full(3, 1e160), qd)",
        EvaluationError,
        "adaptive_step: the result is not finite",
    ),
    arm("squeeze-one-arm", "m.distribute(q, qd, qd, squeeze=1.0)", InputError, "is one arm"),
    arm("squeeze-string", "m.distribute(q, qd, qd, squeeze='1')", InputError, "squeeze: expected a number"),
    # closed chains: every function at q outside the workspace
    facing(
        "facing-H-outside", "m.H([0.0, 1.5, 0.0])", EvaluationError, f"H: q = [0.0, 1.5, 0.0] is {CLOSURE}"
    ),
    facing(
        "facing-forward-dynamics-outside",
        "m.forward_dynamics([0.0, 1.5, 0.0], qd, qd)",
        EvaluationError,
        f"forward_dynamics: q = [0.0, 1.5, 0.0] is {CLOSURE}",
    ),
    facing("facing-arms-outside", "m.arm_configurations([0.0, 1.5, 0.0])", EvaluationError, CLOSURE),
    facing("facing-distribute-outside", "m.distribute([0.0, 1.5, 0.0], qd, qd)", EvaluationError, CLOSURE),
    facing(
        "facing-step-outside",
        "m.controller_step(ctrl, [0.0, 1.5, 0.0], qd, q, qd, qd)",
        EvaluationError,
        f"adaptive_step: q = [0.0, 1.5, 0.0] is {CLOSURE}",
    ),
    facing(
        "facing-squeeze-nan", "m.distribute(q, qd, qd, squeeze=nan)", InputError, "squeeze: must be finite"
    ),
    # loading
    arm(
        "unknown-backend", "coopgen.load_model('paper-arm', backend='fortran')", InputError, "expected one of"
    ),
    arm("unknown-system", "coopgen.load_model('paper-arms')", InputError, "system 'paper-arms': not found"),
    # simulate's arguments
    arm(
        "simulate-dt-negative",
        "simulate(m, line, ctrl, dt=-1.0)",
        InputError,
        "dt, duration: expected positive",
    ),
    arm("simulate-dt-string", "simulate(m, line, ctrl, dt='1e-4')", InputError, "dt: expected a number"),
    arm(
        "simulate-duration-inf",
        "simulate(m, line, ctrl, duration=inf)",
        InputError,
        "duration: must be finite",
    ),
    arm(
        "simulate-too-many-steps",
        "simulate(m, line, ctrl, duration=100.0, dt=1e-6)",
        InputError,
        "more than 1000000 in one run",
    ),
    arm("simulate-control-rate-zero", "simulate(m, line, ctrl, control_rate=0)", InputError, "control_rate"),
    arm(
        "simulate-payload-nan",
        "simulate(m, line, ctrl, disturbances=Disturbances(payload_mass=nan))",
        InputError,
        "payload_mass: must be finite",
    ),
    arm(
        "simulate-friction-over-100",
        "simulate(m, line, ctrl, disturbances=Disturbances(friction_percent=150))",
        InputError,
        "expected 0..100 %",
    ),
    arm(
        "simulate-torque-wrong-shape",
        "simulate(m, line, ctrl, disturbances=Disturbances(torque=lambda t: t))",
        InputError,
        "disturbances.torque: expected",
    ),
    arm("simulate-error-bound-zero", "simulate(m, line, ctrl, error_bound=0)", InputError, "error_bound"),
    arm("simulate-engine", "simulate(m, line, ctrl, engine='fast')", InputError, "engine 'fast': expected"),
    arm("simulate-plant-set", "simulate(m, line, ctrl, plant='table9')", InputError, "no parameter set"),
    arm("simulate-not-a-path", "simulate(m, [0.4, 0, 0.3], ctrl)", InputError, "path: expected a ToolPath"),
    arm(
        "simulate-path-out-of-reach",
        "simulate(m, LinePath([0.4, 0.0, 0.3], [2.0, 0.0, 0.3]), ctrl)",
        TrajectoryError,
        "leaves the workspace at t = ",
    ),
    facing(
        "facing-path-leaves-closed-chain",
        "simulate(m, LinePath([0.5, 0.0, 0.6], [0.5, 0.4, 0.6]), ctrl)",
        TrajectoryError,
        "leaves the closed chain's workspace at t = ",
    ),
    facing(
        "facing-q0-outside", "simulate(m, line, ctrl, q0=[0.0, 1.5, 0.0])", EvaluationError, "q0 = [0.0, 1.5"
    ),
]


def namespace(model: coopgen.Model) -> dict[str, Any]:
    """The names a case's expression may use besides ``m``."""
    path = LinePath([0.4, -0.1, 0.5], [0.4, 0.1, 0.5]) if model.name == "paper-arm" else None
    if model.name == "facing":
        path = LinePath([0.5, -0.1, 0.55], [0.5, 0.1, 0.65])
    return {
        "m": model,
        "np": np,
        "nan": np.nan,
        "inf": np.inf,
        "coopgen": coopgen,
        "q": model.q_nominal if model.is_cooperative else np.array([0.3, -0.5, 0.7]),
        "qd": np.array([0.1, -0.2, 0.3]),
        "nominal": model.param_sets["nominal"],
        "ctrl": paper_controller(model, "adaptive", "line"),
        "line": path,
        "simulate": simulate,
        "Disturbances": Disturbances,
        "LinePath": LinePath,
    }


def outcome(case: Case, model: coopgen.Model) -> BaseException | None:
    """The exception the case raises (None if it raises none)."""
    try:
        eval(case.call, namespace(model))  # the table's own expressions, not input from outside
    except Exception as exc:  # noqa: BLE001 - the test judges what came out
        return exc
    return None


def shown(message: str) -> str:
    """The message as the docs show it: the shipped systems' folder as SHIPPED."""
    root = shipped_root()
    return message.replace(str(root), "SHIPPED") if root is not None else message
