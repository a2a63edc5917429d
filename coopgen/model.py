"""``load_model`` and :class:`Model`: one API over every generated system and backend.

Pinocchio-like: a model is loaded once; each algorithm is a method taking plain arrays, with the
parameter vector ``pi`` last (defaulting to the description's nominal values). Every argument is
checked against ``coopgen.contract`` before the backend sees it, and every result is checked to be
finite: a bad argument is an :class:`~coopgen.errors.InputError`, a model without an answer there an
:class:`~coopgen.errors.EvaluationError` (both ``ValueError``), the same on every backend.

Every function of the contract also takes stacks: an input of shape (N, k) is N values, and the
result is stacked, (N, ...) (``coopgen.batch``), in one call into the C or one CasADi map. On the C
backend the checks are the C's own: a call goes straight to the compiled extension
(``coopgen.backends.c_extension``), and only when that cannot answer does the checked path below run
to say why.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import cooperative
from .arrays import Array, as_array, as_scalar, as_vector
from .backends import Backend
from .backends.casadi import CasadiBackend, system_sizes
from .batch import as_input, raise_first_failing_row, row_of, stack_rows
from .contract import ARGS, FUNCTIONS
from .control import Controller
from .errors import NOT_FINITE, NOT_POSITIVE_DEFINITE, EvaluationError, InputError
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


def fastest_backend() -> str:
    """``"c"`` when a C compiler is at hand (the C backend's calls cost the least), else
    ``"casadi"``: the command line's default."""
    from .backends.c_library import CompilerError, find_compiler

    try:
        find_compiler()
    except CompilerError:
        return "casadi"
    return "c"


def load_model(name_or_path: str | os.PathLike[str], backend: str = "casadi") -> Model:
    """Load a generated system by name (``"paper-arm"``) or by the path of its folder.
    ``backend`` is ``"casadi"`` (saved Functions) or ``"c"`` (the generated C, compiled once into a
    cache). A cell (kind "cell") loads as a :class:`coopgen.objectspace.CellModel`."""
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise InputError(f"backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    if not isinstance(name_or_path, str | os.PathLike):
        raise InputError(
            f"name_or_path: expected a system name or a folder, got {type(name_or_path).__name__}"
        )
    try:
        folder = find_system(name_or_path)
    except ValueError as exc:  # not found: the message names what was searched
        raise InputError(str(exc)) from None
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
        self._fast = backend.fast_functions({"pi": self.param_sets["nominal"]})
        branch = info.ik_branch
        self._point = PointKinematics(
            self.n,
            self.tool_position,
            self.tool_point_jacobian,
            repr(self.name),
            Branch(branch.joint, branch.sign) if branch else None,
            tuple(j.type == "revolute" for j in info.joints),
            batched=True,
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
        fast = self._fast.get(name)
        if fast is not None:
            out = fast(*args)
            if out is not None:
                return out
        return self._checked_call(name, args)[0]

    def _call_all(self, name: str, *args: Any) -> list[Array]:
        return self._checked_call(name, args)

    def _checked_call(self, name: str, args: tuple[Any, ...]) -> list[Array]:
        spec = FUNCTIONS[name]
        values, stacked = [], []
        for arg_name, x in zip(spec.inputs, args):
            if arg_name == "pi" and x is None:
                value, stack = self.param_sets["nominal"], False
            elif len(shape := ARGS[arg_name].size(self.sizes)) == 1:
                value, stack = as_input(x, shape[0], arg_name)
            else:
                value, stack = as_array(x, shape, arg_name), False
            values.append(value)
            stacked.append(stack)
        rows = stack_rows(spec.inputs, values, stacked)
        if rows is not None and len(spec.outputs) > 1:  # tool_pose: row by row
            per_row = [self._checked_call(name, tuple(row_of(values, stacked, k))) for k in range(rows)]
            return [np.array([r[i] for r in per_row]) for i in range(len(spec.outputs))]
        if rows is not None:
            return [self._stacked_call(name, values, stacked, rows)]
        if self._closure_checked and spec.inputs[0] == "q" and name in _CLOSED_CHAIN:
            cooperative.check_closure(self, values[0], name)
        try:
            outs = (
                self.backend.call_all(name, *values)
                if len(spec.outputs) > 1
                else [self.backend.call(name, *values)]
            )
        except EvaluationError as exc:  # the C's codes: the same message as the checks below
            raise EvaluationError(
                f"{name}: {exc.reason} at {_describe(spec.inputs, values)}", exc.reason
            ) from exc
        for out in outs:
            if not np.all(np.isfinite(out)):
                reason = NOT_FINITE
                if name == "forward_dynamics" and not _positive_definite(
                    self.backend.call("H", values[0], values[3])
                ):
                    reason = NOT_POSITIVE_DEFINITE  # CasADi's Cholesky of such an H is NaN
                raise EvaluationError(f"{name}: {reason} at {_describe(spec.inputs, values)}", reason)
        return outs

    def _stacked_call(self, name: str, values: list[Array], stacked: list[bool], rows: int) -> Array:
        spec = FUNCTIONS[name]
        shape = ARGS[spec.outputs[0]].size(self.sizes)
        if rows == 0:
            return np.zeros((0, *shape))
        if self._closure_checked and spec.inputs[0] == "q" and name in _CLOSED_CHAIN:
            cooperative.check_closure_rows(self, values[0] if stacked[0] else values[0][None, :])
        single = partial(self._checked_call, name)  # the checks that name a reason: only on failure
        try:
            out = self.backend.call_stacked(name, rows, values, stacked)
        except (EvaluationError, InputError) as exc:  # a C code for a row: that row's message
            raise_first_failing_row(single, values, stacked, rows)
            raise exc
        if not np.isfinite(out).all():
            raise_first_failing_row(single, values, stacked, rows)
            raise EvaluationError(f"{name}: {NOT_FINITE} in a stacked result")  # no row fails alone
        return out

    # --- dynamics ----------------------------------------------------------------------------
    def H(self, q: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """Joint-space inertia matrix H(q), n x n (a stack of q or pi: (N, n, n))."""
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
        elbow-up for the paper's arm). A point out of reach, or a starting guess ``q0`` beyond
        +-``coopgen.ik.START_LIMIT``, raises :class:`InputError`."""
        start = None if q0 is None else as_vector(q0, self.n, "q0")
        target = as_vector(p, 3, "p")
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # a far point overflows |p - tool|^2
                return solve_ik(self._point, target, start)
        except InputError as exc:  # a Newton step that overflowed to a non-finite q: nothing near
            raise InputError(f"p = {target.tolist()}: out of reach of {self.name!r} ({exc})") from None
        except ValueError as exc:  # the solver's refusals: out of reach, a start outside its domain
            raise InputError(str(exc)) from None

    # --- controllers -------------------------------------------------------------------------
    def controller_step(
        self, ctrl: Controller, q: ArrayLike, qd: ArrayLike, q_des: ArrayLike, qd_des: ArrayLike,
        qdd_des: ArrayLike, x: ArrayLike | None = None,
    ) -> tuple[Array, ...]:  # fmt: skip
        """One evaluation of ``ctrl`` (bound to this model) at a state and reference sample, with
        the controller's state ``x`` (pi_hat for the adaptive law): its C step on the C backend,
        its Python reference otherwise. Returns the step's outputs (tau first)."""
        if not isinstance(ctrl, Controller):
            raise InputError(f"ctrl: expected a coopgen.control.Controller, got {type(ctrl).__name__}")
        bound = ctrl.bind(self)
        names = bound.step.inputs[:5]
        reference = [as_vector(v, self.n, k) for v, k in zip((q, qd, q_des, qd_des, qdd_des), names)]
        state = bound.initial_state() if x is None else as_vector(x, len(bound.initial_state()), "x")
        name = bound.step.name
        shown = (*names, "x")
        if self._closure_checked:
            cooperative.check_closure(self, reference[0], name)
        try:
            if self.backend.has(name) and bound.c_unsupported() is None:
                out = tuple(self.backend.call_all(name, *reference, *bound.step_inputs(state)))
            else:
                with np.errstate(over="ignore", invalid="ignore"):  # an overflow is checked below
                    out = bound.reference_step(self, *reference, state)
        except EvaluationError as exc:
            raise EvaluationError(
                f"{name}: {exc.reason} at {_describe(shown, [*reference, state])}", exc.reason
            ) from exc
        if not all(np.all(np.isfinite(o)) for o in out):
            raise EvaluationError(f"{name}: {NOT_FINITE} at {_describe(shown, [*reference, state])}")
        return out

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
        s = as_scalar(squeeze, "squeeze")
        if not self.is_cooperative:
            if s != 0.0:
                raise InputError(f"squeeze = {s}: {self.name!r} is one arm, it has no contact line")
            return [tv.copy()]
        if self._closure_checked:
            cooperative.check_closure(self, qv, "distribute")
        out = cooperative.distribute(self, qv, tv, s)
        if not all(np.all(np.isfinite(P)) for P in out):
            raise EvaluationError(
                f"distribute: {NOT_FINITE} at {_describe(('q', 'tau'), [qv, tv])}, squeeze = {s:.3g}"
            )
        return out


# The functions whose value at q needs the closed chain to exist there.
_CLOSED_CHAIN = {"H", "C", "G", "Y", "inverse_dynamics", "forward_dynamics"}


def _positive_definite(H: Array) -> bool:
    if not np.all(np.isfinite(H)):
        return False
    try:
        np.linalg.cholesky(H)
    except np.linalg.LinAlgError:
        return False
    return True


def _describe(names: tuple[str, ...], values: list[Array]) -> str:
    """The arguments' ranges, for a message: ``q in [-0.3, 1.2], pi in [0.01, 3]``."""
    parts = []
    for name, v in zip(names, values):
        a = np.asarray(v)
        parts.append(f"{name} in [{a.min():.3g}, {a.max():.3g}]" if a.size else name)
    return ", ".join(parts)
