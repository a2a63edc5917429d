"""Controllers in a cell's object space: :class:`ObjectSpace` runs any controller of
``coopgen.control`` (adaptive, robust, computed torque) on the object's pose and the postures.

Why an adapter and not object-space copies of the laws: a law is a function of the regressor
Y(q, q', v0, a0) and of sigma only (``Controller.law``), and the cell's model already is in object
coordinates (Y_o pi = Lambda a + mu v + g with Lambda' - 2 mu skew). What the coordinates change is
the tracking error, and only its orientation part: the position and the postures are vectors, the
orientation is a rotation. So the adapter supplies the errors and the Lyapunov function's error
term, and the law, its state, its projection, its signals and its own Lyapunov term stay the
wrapped controller's: each law is written once and every new one works in object space.

Errors (``geometry.py``; world axes): with x_d, xi_d, xi_d' the reference,

    e  = (p_d - p,  e_R = 1/2 vee(R_d R^T - R R_d^T),  s_d - s),
    e' = (v_d - v,  e_R',  s_d' - s'),
    v0 = xi_d + Lambda e,  a0 = xi_d' + Lambda e',  sigma = v0 - xi,

and F = law(Y_o(x, xi, v0, a0), sigma) is the generalized force (``CellModel.distribute`` turns
it into joint torques). With the plant the model, Lambda sigma' + mu sigma + K_D sigma = -Y_o
(pi_hat - pi) as in joint space, and

    V = 1/2 sigma^T Lambda sigma + e_p^T Lambda_p K_p e_p + c Psi + e_s^T Lambda_s K_s e_s (+ own),

Psi = tr(I - R_d R^T), has V' = -e'^T K_D e' - e^T Lambda K_D Lambda e (+ the law's own term,
which the adaptive law cancels) because Psi' = 2 e_R . (w_d - w): the rotation's three entries of
Lambda K_D must be one number c, which binding checks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import as_vector
from ..contract import ARGS, RUN_ARGS, Arg, FunctionSpec
from ..control import NUMPY, Controller, ControlOutput
from ..control.base import log_arguments
from ..errors import InputError
from .geometry import orientation_energy, orientation_error, orientation_error_rate, quaternion_matrix

if TYPE_CHECKING:
    from .model import CellModel

Reference = tuple[Any, Any, Any]  # (x_d, xi_d, xi_d') at one instant
REFERENCE_INPUTS = ("x", "xi", "x_des", "xi_des", "xidot_des")
STEP_ARGS = {
    a.name: a
    for a in (
        Arg("x_des", ("nx",), "m; 1; rad", "desired configuration (object position, quaternion, postures)"),
        Arg("xi_des", ("n",), "m/s; rad/s", "desired object twist (world axes) and posture rates"),
        Arg("xidot_des", ("n",), "m/s^2; rad/s^2", "desired xi'"),
    )
}


def object_errors(ops: Any, x: Any, xi: Any, ref: Reference, lam: Any) -> tuple[Any, ...]:
    """(e, e', v0, a0, sigma) of the module docstring."""
    x_d, xi_d, xidot_d = ref
    R, R_d = quaternion_matrix(ops, x[3:7]), quaternion_matrix(ops, x_d[3:7])
    e = ops.vector([x_d[:3] - x[:3], orientation_error(ops, R_d, R), x_d[7:] - x[7:]])
    e_rot = orientation_error_rate(ops, R_d, R, xi_d[3:6], xi[3:6])
    ed = ops.vector([xi_d[:3] - xi[:3], e_rot, xi_d[6:] - xi[6:]])
    v0 = xi_d + lam * e
    a0 = xidot_d + lam * ed
    return e, ed, v0, a0, v0 - xi


def object_step(law: type[Controller]) -> FunctionSpec:
    """The C step of ``law`` in a cell's object space: the law's own inputs after the cell's state
    and reference, F for tau (``<prefix>_object_<law>_step``)."""
    inner = law.step
    own = tuple(a for a in inner.inputs if a not in ("q", "qd", "q_des", "qd_des", "qdd_des"))
    outputs = tuple("F" if a == "tau" else a for a in inner.outputs)
    summary = f"{inner.summary.split(':')[0]} in object space (errors on SE(3)): F for tau."
    return FunctionSpec(
        f"object_{inner.name}",
        f"object_{inner.c_name}",
        REFERENCE_INPUTS + own,
        outputs,
        summary,
        kinds=("cell",),
    )


def step_table(law: type[Controller]) -> dict[str, Arg]:
    """Every argument of ``object_step(law)``."""
    return ARGS | law.step_args | STEP_ARGS


RUN_ONLY = {
    a.name: a
    for a in (
        Arg("x0", ("nx",), "m; 1; rad", "configuration at t = 0 (object position, quaternion, postures)"),
        Arg("xi0", ("n",), "m/s; rad/s", "object twist (world axes) and posture rates at t = 0"),
        Arg("ref_x", ("grid", "nx"), "m; 1; rad", "x_des at t_j = j dt / 2, j = 0 .. 2 steps"),
        Arg("ref_xi", ("grid", "n"), "m/s; rad/s", "xi_des at the same times"),
        Arg("ref_xidot", ("grid", "n"), "m/s^2; rad/s^2", "xidot_des at the same times"),
        Arg("sampled", (), "", "1: the law once per step, held over it (a controller at 1/dt Hz); "
            "0: the law at every RK4 stage", flag=True),
        Arg("log_x", ("rows", "nx"), "m; 1; rad", "x at the logged steps"),
        Arg("log_xi", ("rows", "n"), "m/s; rad/s", "xi at the logged steps"),
        Arg("log_F", ("rows", "n"), "N; N m", "the law's F applied from each logged step"),
    )
}  # fmt: skip
RUN_INPUTS = ("ref_x", "ref_xi", "ref_xidot", "plant_pi", "dt", "steps", "decimation", "sampled")


def object_simulation(law: type[Controller]) -> tuple[FunctionSpec, dict[str, Arg]]:
    """The whole-run simulator of ``law`` in a cell's object space, ``<prefix>_object_simulate_<law>``,
    and its argument table: RK4 of the cell's model under the law (``coopgen.objectspace.simulate``),
    the quaternion scaled back to unit length and the law's state projected after each step."""
    step = object_step(law)
    table = step_table(law) | RUN_ARGS | RUN_ONLY
    own = step.inputs[len(REFERENCE_INPUTS) :]
    logs = log_arguments(law, table)
    spec = FunctionSpec(
        f"object_simulate_{law.name}",
        f"object_simulate_{law.name}",
        ("x0", "xi0", *own, *RUN_INPUTS),
        ("log_x", "log_xi", "log_F", "log_V", *logs, "stopped_at"),
        f"A whole run of the {law.title} law in object space: RK4 of the cell's model (the plant, "
        "parameters plant_pi) under the law, logged at every decimation-th step.",
        kinds=("cell",),
    )
    return spec, table


@dataclass(frozen=True)
class ObjectSpace(Controller):
    """``law`` (any :class:`coopgen.control.Controller`, its gains over the cell's n velocity
    coordinates: translation, rotation, postures) run on the object's pose."""

    law_of: Controller

    title: ClassVar[str] = "in object space"
    step_args: ClassVar[dict[str, Arg]] = STEP_ARGS

    # the wrapped controller's identity, state and signals
    @property
    def name(self) -> str:  # type: ignore[override]
        return self.law_of.name

    @property
    def state(self) -> Any:  # type: ignore[override]
        return self.law_of.state

    @property
    def signals(self) -> Any:  # type: ignore[override]
        return self.law_of.signals

    @property
    def lam(self) -> Any:  # type: ignore[override]
        return self.law_of.lam

    @property
    def kd(self) -> Any:  # type: ignore[override]
        return self.law_of.kd

    @property
    def step(self) -> FunctionSpec:  # type: ignore[override]
        return object_step(type(self.law_of))

    def bind(self, model: CellModel) -> ObjectSpace:  # type: ignore[override]
        inner = self.law_of.bind(model)
        product = np.asarray(inner.lam)[3:6] * np.asarray(inner.kd)[3:6]
        if np.ptp(product) > 1e-12 * np.abs(product).max():
            raise InputError(
                f"lam, kd: the rotation's entries (4-6) need equal lam_j * kd_j (the Lyapunov function's "
                f"orientation term is one number times tr(I - R_d R^T)), got {product.tolist()}"
            )
        return ObjectSpace(inner)

    def bind_own(self, model: CellModel) -> dict[str, Any]:  # type: ignore[override]
        return {}

    def initial_state(self) -> Any:
        return self.law_of.initial_state()

    def law(self, ops: Any, Y: Any, sigma: Any, x: Any) -> ControlOutput:
        return self.law_of.law(ops, Y, sigma, x)

    def control(self, ops: Any, regressor: Any, q: Any, qd: Any, ref: Reference, x: Any) -> ControlOutput:
        """The law at the configuration ``q`` (x of the cell) and velocity ``qd`` (xi)."""
        _, _, v0, a0, sigma = object_errors(ops, q, qd, ref, self.lam)
        return self.law_of.law(ops, regressor(q, qd, v0, a0), sigma, x)

    def project(self, ops: Any, x: Any) -> Any:
        return self.law_of.project(ops, x)

    def lyapunov(self, ops: Any, H: Any, q: Any, qd: Any, ref: Reference, x: Any, plant_pi: Any) -> Any:
        e, _, _, _, sigma = object_errors(ops, q, qd, ref, self.lam)
        lk = self.lam * self.kd
        tr = ops.transpose
        R, R_d = quaternion_matrix(ops, q[3:7]), quaternion_matrix(ops, ref[0][3:7])
        V = 0.5 * ops.matmul(tr(sigma), ops.matmul(H, sigma))
        V = V + ops.matmul(tr(e[:3]), lk[:3] * e[:3]) + ops.matmul(tr(e[6:]), lk[6:] * e[6:])
        V = V + lk[3] * orientation_energy(ops, R_d, R)
        return V + self.law_of.own_lyapunov(ops, x, plant_pi)

    def effective_parameters(self, signals: dict[str, Any]) -> Any:
        return self.law_of.effective_parameters(signals)

    def step_inputs(self, x: Any) -> list[Any]:
        return self.law_of.step_inputs(x)

    def step_outputs(self, out: ControlOutput) -> tuple[Any, ...]:
        return self.law_of.step_outputs(out)

    def reference_step(
        self, model: CellModel, q: ArrayLike, qd: ArrayLike, q_des: ArrayLike, qd_des: ArrayLike,
        qdd_des: ArrayLike, x: ArrayLike | None = None,
    ) -> tuple[Any, ...]:  # fmt: skip
        """(F, then the law's other outputs) at the cell's state (x, xi) and reference, in numpy."""
        sizes = {"x": model.nx, "x_des": model.nx}
        names = REFERENCE_INPUTS
        args = [
            as_vector(v, sizes.get(k, model.n), k) for v, k in zip((q, qd, q_des, qd_des, qdd_des), names)
        ]
        state = self.initial_state() if x is None else as_vector(x, len(self.initial_state()), "state")
        out = self.control(NUMPY, model.Y, args[0], args[1], (args[2], args[3], args[4]), state)
        return self.step_outputs(out)
