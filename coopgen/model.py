"""``load_model`` and :class:`Model`: one API over every generated system and backend.

Pinocchio-like: a model is loaded once; each algorithm is a method taking plain arrays, with the
parameter vector ``pi`` last (defaulting to the description's nominal values). Every argument is
checked against ``coopgen.contract`` before the backend sees it, and every result is checked to be
finite: a bad argument is an :class:`~coopgen.errors.InputError`, a model without an answer there an
:class:`~coopgen.errors.EvaluationError` (both ``ValueError``), the same on every backend.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import cooperative
from .arrays import Array, as_array, as_vector
from .backends import Backend
from .backends.casadi import CasadiBackend, system_sizes
from .contract import ARGS, FUNCTIONS
from .control import Controller
from .errors import EvaluationError, InputError
from .ik import Branch, PointKinematics, solve_ik
from .schema import SystemInfo, read_system_info
from .systems import MODEL_FILE, available_systems, find_system

BACKENDS = ("casadi", "c")


@dataclass(frozen=True)
class JointLimits:
    """Per joint: position range (rad or m), speed and effort bounds; +-inf where there is none."""

    lower: Array
    upper: Array
    velocity: Array
    effort: Array

    @staticmethod
    def of(info: SystemInfo) -> JointLimits:
        def column(key: str, default: float) -> Array:
            values = [getattr(j, key) for j in info.joints]
            return np.array([default if v is None else v for v in values], dtype=float)

        return JointLimits(
            column("lower", -np.inf),
            column("upper", np.inf),
            column("velocity", np.inf),
            column("effort", np.inf),
        )


def available_models() -> list[str]:
    """Names of the systems ``load_model`` finds (``$COOPGEN_PATH``, then the shipped ones)."""
    return sorted(available_systems())


def load_model(name_or_path: str | os.PathLike[str], backend: str = "casadi") -> Model:
    """Load a generated system by name (``"paper-arm"``) or by the path of its folder.
    ``backend`` is ``"casadi"`` (saved Functions) or ``"c"`` (the generated C, compiled once into a
    cache). A cell (kind "cell") loads as a :class:`coopgen.objectspace.CellModel`."""
    if backend not in BACKENDS:
        raise InputError(f"backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    folder = find_system(name_or_path)
    info = read_system_info(folder / MODEL_FILE)
    if backend == "casadi":
        impl: Backend = CasadiBackend(folder, info)
    else:
        from .backends.c import CBackend  # compiles on load: only when asked for

        impl = CBackend(folder, info)
    if info.kind == "cell":
        from .objectspace.model import CellModel  # coordinates of the object's pose

        return CellModel(folder, info, impl)  # type: ignore[return-value]
    return Model(folder, info, impl)


class Model:
    """A generated system: joint-space dynamics, regressor and tool kinematics."""

    def __init__(self, folder: Path, info: SystemInfo, backend: Backend):
        self.folder = folder
        self.info = info
        self.backend = backend
        self.name = info.name
        self.kind = info.kind
        self.n = info.n_joints
        self.param_names = list(info.param_names)
        self.param_sets = {k: np.asarray(v, dtype=float) for k, v in info.param_sets.items()}
        self.base_parameters = list(info.base_parameters.expressions)
        self.gravity = info.gravity
        self.sizes = system_sizes(info)
        self._closure_checked = "constraint_residual" in info.functions
        branch = info.ik_branch
        self._point = PointKinematics(
            self.n,
            self.tool_position,
            self.tool_point_jacobian,
            repr(self.name),
            Branch(branch.joint, branch.sign) if branch else None,
            tuple(j.type == "revolute" for j in info.joints),
        )

    def __repr__(self) -> str:
        return f"Model({self.name!r}, n={self.n}, params={self.n_params}, backend={self.backend.name!r})"

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    @property
    def is_cooperative(self) -> bool:
        return self.kind == "cooperative"

    @property
    def q_nominal(self) -> Array:
        """A configuration inside the system's workspace: a cooperative system's nominal pose
        (where every arm reaches its contact), else the zero pose."""
        if self.info.cooperative is not None:
            return np.asarray(self.info.cooperative.arms[0].q_nominal, dtype=float)
        return np.zeros(self.n)

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.info.joints]

    @property
    def joint_types(self) -> list[str]:
        """ "revolute" or "prismatic" per joint."""
        return [j.type for j in self.info.joints]

    @property
    def limits(self) -> JointLimits:
        """The description's joint limits (position, velocity, effort; +-inf where none)."""
        return JointLimits.of(self.info)

    # --- calling the contract's functions ----------------------------------------------------
    def _call(self, name: str, *args: Any) -> Array:
        return self._call_all(name, *args)[0]

    def _call_all(self, name: str, *args: Any) -> list[Array]:
        spec = FUNCTIONS[name]
        values = []
        for arg_name, x in zip(spec.inputs, args):
            if arg_name == "pi" and x is None:
                values.append(self.param_sets["nominal"])
            else:
                values.append(as_array(x, ARGS[arg_name].size(self.sizes), arg_name))
        if self._closure_checked and spec.inputs[0] == "q" and name in _CLOSED_CHAIN:
            cooperative.check_closure(self, values[0])
        outs = (
            self.backend.call_all(name, *values)
            if len(spec.outputs) > 1
            else [self.backend.call(name, *values)]
        )
        for out in outs:
            if not np.all(np.isfinite(out)):
                raise EvaluationError(f"{name}: the result is not finite at {_describe(spec.inputs, values)}")
        return outs

    # --- dynamics ----------------------------------------------------------------------------
    def H(self, q: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """Joint-space inertia matrix H(q), n x n."""
        return self._call("H", q, pi)

    def C(self, q: ArrayLike, qd: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """Coriolis/centrifugal matrix in Christoffel form: H' - 2C is skew."""
        return self._call("C", q, qd, pi)

    def G(self, q: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """Gravity torques G(q), length n."""
        return self._call("G", q, pi)

    def Y(self, q: ArrayLike, qd: ArrayLike, v: ArrayLike, a: ArrayLike) -> Array:
        """Slotine-Li regressor: Y(q, q', v, a) pi = H a + C(q, q') v + G, n x n_params."""
        return self._call("Y", q, qd, v, a)

    def inverse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, pi: ArrayLike | None = None
    ) -> Array:
        """tau = H qdd + C qd + G."""
        return self._call("inverse_dynamics", q, qd, qdd, pi)

    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, pi: ArrayLike | None = None
    ) -> Array:
        """qdd = H^-1 (tau - C qd - G); an :class:`EvaluationError` where H(q, pi) is not positive
        definite (no physical body has such parameters)."""
        return self._call("forward_dynamics", q, qd, tau, pi)

    # --- kinematics --------------------------------------------------------------------------
    def tool_position(self, q: ArrayLike) -> Array:
        """The tool point (the tool frame's origin) in the base frame, metres."""
        return self._call("tool_position", q)

    def tool_pose(self, q: ArrayLike) -> tuple[Array, Array]:
        """The tool frame: its origin p (3, metres) and rotation R (3 x 3, base <- tool)."""
        p, R = self._call_all("tool_pose", q)
        return p, R

    def tool_jacobian(self, q: ArrayLike) -> Array:
        """The tool frame's Jacobian, 6 x n, in the base frame: [v; w] = J q', the linear
        velocity of the tool point on top, the angular velocity below."""
        return self._call("tool_jacobian", q)

    def tool_jdot_qd(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """J'(q, q') q' of the frame Jacobian (6): [a; alpha] = J q'' + J' q'."""
        return self._call("tool_jdot_qd", q, qd)

    def tool_point_jacobian(self, q: ArrayLike) -> Array:
        """d(tool point)/dq, 3 x n: the top rows of :meth:`tool_jacobian`."""
        return self._call("tool_point_jacobian", q)

    def tool_point_jdot_qd(self, q: ArrayLike, qd: ArrayLike) -> Array:
        """Jp'(q, q') q', the velocity-product part of the tool point's acceleration (3)."""
        return self._call("tool_point_jdot_qd", q, qd)

    def ik(self, p: ArrayLike, q0: ArrayLike | None = None) -> Array:
        """Joint angles that put the tool point at ``p`` (the description's preferred branch,
        elbow-up for the paper's arm). A point out of reach raises ``ValueError``."""
        start = None if q0 is None else as_vector(q0, self.n, "q0")
        return solve_ik(self._point, as_vector(p, 3, "p"), start)

    # --- controllers -------------------------------------------------------------------------
    def controller_step(
        self, ctrl: Controller, q: ArrayLike, qd: ArrayLike, q_des: ArrayLike, qd_des: ArrayLike,
        qdd_des: ArrayLike, x: ArrayLike | None = None,
    ) -> tuple[Array, ...]:  # fmt: skip
        """One evaluation of ``ctrl`` (bound to this model) at a state and reference sample, with
        the controller's state ``x`` (pi_hat for the adaptive law): its C step on the C backend,
        its Python reference otherwise. Returns the step's outputs (tau first)."""
        bound = ctrl.bind(self)
        state = bound.initial_state() if x is None else as_vector(x, len(bound.initial_state()), "x")
        if not self.backend.has(bound.step.name):
            return bound.reference_step(self, q, qd, q_des, qd_des, qdd_des, state)
        reference = [
            as_vector(v, self.n, k) for v, k in zip((q, qd, q_des, qd_des, qdd_des), bound.step.inputs)
        ]
        return tuple(self.backend.call_all(bound.step.name, *reference, *bound.step_inputs(state)))

    # --- cooperative systems -----------------------------------------------------------------
    def arm_configurations(self, q: ArrayLike) -> list[Array]:
        """Every arm's joint vector at reduced coordinates ``q`` (arm 1's joints); for a single
        arm, ``[q]``. A ``q`` at which an arm cannot keep its contact raises ``ValueError``."""
        qv = as_vector(q, self.n, "q")
        if not self.is_cooperative:
            return [qv.copy()]
        return cooperative.arm_configurations(self, qv)

    def distribute(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, squeeze: float = 0.0) -> list[Array]:
        """Per-arm joint torques P_i whose reduced torque sum_i W_i^T P_i is ``tau``: the
        minimum-norm split (equal sharing when the arms move alike), plus ``squeeze`` newtons of
        internal force along the contact line (positive compresses the object), which adds no
        reduced torque. For a single arm, ``[tau]``."""
        qv, tv = as_vector(q, self.n, "q"), as_vector(tau, self.n, "tau")
        as_vector(qd, self.n, "qd")
        if not np.isfinite(squeeze):
            raise InputError(f"squeeze: must be finite, got {squeeze!r}")
        if not self.is_cooperative:
            if squeeze != 0.0:
                raise InputError(f"squeeze = {squeeze}: {self.name!r} is one arm, it has no contact line")
            return [tv.copy()]
        return cooperative.distribute(self, qv, tv, float(squeeze))


# The functions whose value at q needs the closed chain to exist there.
_CLOSED_CHAIN = {"H", "C", "G", "Y", "inverse_dynamics", "forward_dynamics"}


def _describe(names: tuple[str, ...], values: list[Array]) -> str:
    """The arguments' ranges, for a message: ``q in [-0.3, 1.2], pi in [0.01, 3]``."""
    parts = []
    for name, v in zip(names, values):
        a = np.asarray(v)
        parts.append(f"{name} in [{a.min():.3g}, {a.max():.3g}]" if a.size else name)
    return ", ".join(parts)
