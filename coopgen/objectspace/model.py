""":class:`CellModel`: a cell's object-space model (two arms holding one object), loaded by
``coopgen.load_model`` for a system of kind "cell".

Coordinates x = (p_o, quaternion (x, y, z, w) world <- object, posture joints), velocity
xi = (object twist [v; w] in world axes, v of its frame's origin; posture rates). The joint-space
names of :class:`coopgen.Model` keep their roles in these coordinates: ``H`` is Lambda(x), ``C``
is mu(x, xi), ``G`` is g(x) and ``Y`` is Y_o(x, xi, v, a), with Y_o pi = Lambda a + mu v + g, so a
law written over (Y, sigma) works here unchanged (``coopgen.objectspace.control``).

Every argument is checked against ``coopgen.contract`` and every result must be finite, as for
:class:`coopgen.Model`; a configuration where the arms' inverse kinematics does not close both
grasps is an :class:`~coopgen.errors.EvaluationError`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import Array, as_array, as_vector
from ..backends import Backend
from ..contract import ARGS, FUNCTIONS
from ..errors import EvaluationError, InputError
from ..schema import SystemInfo

if TYPE_CHECKING:
    from .control import ObjectSpace

CLOSURE_TOL = 1e-9  # m and rad: a grasp further than this from its tool frame is not held
NEEDS_NO_ARMS = ("cell_pose_rate", "cell_internal_wrench", "cell_closure", "cell_arm_configurations")


class CellModel:
    """A generated cell: object-space dynamics, regressor, per-arm maps and the wrench split."""

    kind = "cell"
    is_cooperative = False

    def __init__(self, folder: Path, info: SystemInfo, backend: Backend):
        if info.cell is None:
            raise InputError(f"{folder}: model.json has no cell table")
        self.folder, self.info, self.backend = folder, info, backend
        self.name = info.name
        self.cell = info.cell
        self.sizes = info.sizes
        self.n, self.nx, self.m = self.sizes["n"], self.sizes["nx"], self.sizes["m"]
        self.param_names = list(info.param_names)
        self.param_sets = {k: np.asarray(v, dtype=float) for k, v in info.param_sets.items()}
        self.base_parameters = list(info.base_parameters.expressions)
        self.gravity = info.gravity

    def __repr__(self) -> str:
        return f"CellModel({self.name!r}, n={self.n}, params={self.n_params}, backend={self.backend.name!r})"

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    @property
    def x_nominal(self) -> Array:
        """The nominal configuration (the description's object pose, the postures there)."""
        return np.asarray(self.cell.x_nominal, dtype=float)

    @property
    def q_nominal(self) -> Array:
        return self.x_nominal

    @property
    def arm_names(self) -> list[str]:
        return [a.name for a in self.cell.arms]

    @property
    def arm_sizes(self) -> list[int]:
        return self.info.arm_sizes

    @property
    def posture(self) -> list[str]:
        """The posture joints (coordinates 7.. of x), as ``<arm>.<joint>``."""
        return list(self.cell.configuration[7:])

    # --- calling the contract's functions ----------------------------------------------------
    def _call_all(self, name: str, *args: Any) -> list[Array]:
        spec = FUNCTIONS[name]
        values = []
        for arg_name, x in zip(spec.inputs, args):
            if arg_name == "pi" and x is None:
                values.append(self.param_sets["nominal"])
            else:
                values.append(as_array(x, ARGS[arg_name].size(self.sizes), arg_name))
        if spec.inputs[0] == "x":
            if not np.linalg.norm(values[0][3:7]) > 0:
                raise InputError(f"x: the quaternion x[3:7] is zero, got {values[0].tolist()}")
            if name not in NEEDS_NO_ARMS:
                self.check_closure(values[0])
        outs = self.backend.call_all(name, *values)
        for out in outs:
            if not np.all(np.isfinite(out)):
                raise EvaluationError(f"{name}: the result is not finite at x = {values[0].tolist()}")
        return outs

    def _call(self, name: str, *args: Any) -> Array:
        return self._call_all(name, *args)[0]

    def closure(self, x: ArrayLike) -> Array:
        """Each grasp's error (position m, angle rad) at x: zero where the arms close the chain."""
        return self._call("cell_closure", x)

    def check_closure(self, x: Array) -> None:
        """:class:`EvaluationError` where the arms' inverse kinematics does not close both grasps."""
        r = self.backend.call("cell_closure", x).ravel()
        if not np.all(np.isfinite(r)) or np.max(np.abs(r)) > CLOSURE_TOL:
            raise EvaluationError(
                f"x = {np.asarray(x).tolist()}: the arms cannot hold both grasps there (grasp error "
                f"{np.max(np.abs(r)):.3g}); x is outside the cell's workspace"
            )

    # --- object-space dynamics ------------------------------------------------------------------
    def Lambda(self, x: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """Lambda(x) = M_o + sum_i W_i^T H_i W_i, n x n."""
        return self._call("cell_inertia", x, pi)

    def mu(self, x: ArrayLike, xi: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """mu(x, xi), n x n: Lambda' - 2 mu is skew, mu xi the velocity forces."""
        return self._call("cell_coriolis", x, xi, pi)

    def g(self, x: ArrayLike, pi: ArrayLike | None = None) -> Array:
        """g(x), the gravity force (n)."""
        return self._call("cell_gravity", x, pi)

    def Y(self, x: ArrayLike, xi: ArrayLike, v: ArrayLike, a: ArrayLike) -> Array:
        """Y_o(x, xi, v, a) with Y_o pi = Lambda a + mu(x, xi) v + g, n x n_params."""
        return self._call("cell_regressor", x, xi, v, a)

    H, C, G = Lambda, mu, g  # the joint-space names, in object-space coordinates

    def inverse_dynamics(
        self, x: ArrayLike, xi: ArrayLike, xidot: ArrayLike, pi: ArrayLike | None = None
    ) -> Array:
        """F = Lambda xi' + mu xi + g: the generalized force (wrench on the object about its origin,
        world axes; posture torques)."""
        return self._call("cell_inverse_dynamics", x, xi, xidot, pi)

    def forward_dynamics(
        self, x: ArrayLike, xi: ArrayLike, F: ArrayLike, pi: ArrayLike | None = None
    ) -> Array:
        """xi' = Lambda^-1 (F - mu xi - g)."""
        return self._call("cell_forward_dynamics", x, xi, F, pi)

    def pose_rate(self, x: ArrayLike, xi: ArrayLike) -> Array:
        """x' from xi (the quaternion's rate is 1/2 (0, w) (x) quaternion)."""
        return self._call("cell_pose_rate", x, xi)

    # --- the arms -------------------------------------------------------------------------------
    def _split(self, v: Array) -> list[Array]:
        out, k = [], 0
        for n in self.arm_sizes:
            out.append(np.array(v[k : k + n], dtype=float))
            k += n
        return out

    def arm_configurations(self, x: ArrayLike) -> list[Array]:
        """Each arm's joints at x (its inverse kinematics)."""
        xv = as_vector(x, self.nx, "x")
        self.check_closure(xv)
        return self._split(self._call("cell_arm_configurations", xv).ravel())

    def arm_maps(self, x: ArrayLike) -> list[Array]:
        """W_i(x) with arm i's joint rates q_i' = W_i xi (and F = sum_i W_i^T tau_i)."""
        W = self._call("cell_arm_maps", x)
        out, k = [], 0
        for n in self.arm_sizes:
            out.append(W[k : k + n])
            k += n
        return out

    def arm_motion(self, x: ArrayLike, xi: ArrayLike, xidot: ArrayLike) -> tuple[list[Array], list[Array]]:
        """Each arm's joint rates and accelerations for the motion (xi, xi')."""
        qd, qdd = self._call_all("cell_arm_motion", x, xi, xidot)
        return self._split(qd.ravel()), self._split(qdd.ravel())

    def distribute(
        self, x: ArrayLike, xi: ArrayLike, F: ArrayLike, internal: ArrayLike | None = None,
        pi: ArrayLike | None = None,
    ) -> list[Array]:  # fmt: skip
        """Each arm's joint torques for the generalized force F: the minimum-norm grasp wrenches
        plus the ``internal`` wrench (object axes: arm 1's wrench about the object's origin against
        arm 2's; default none), which does not move the object; sum_i W_i^T tau_i = F."""
        torques, _ = self.split_wrenches(x, xi, F, internal, pi)
        return torques

    def split_wrenches(
        self, x: ArrayLike, xi: ArrayLike, F: ArrayLike, internal: ArrayLike | None = None,
        pi: ArrayLike | None = None,
    ) -> tuple[list[Array], list[Array]]:  # fmt: skip
        """(each arm's joint torques, each grasp's wrench on the object: force, moment about the
        grasp point, world axes) of :meth:`distribute`."""
        y = np.zeros(6) if internal is None else internal
        tau, f = self._call_all("cell_distribute", x, xi, F, y, pi)
        rows = [6 if a.grasp.type == "rigid" else 3 for a in self.cell.arms]
        return self._split(tau.ravel()), [f.ravel()[: rows[0]], f.ravel()[rows[0] :]]

    def controller_step(
        self, ctrl: ObjectSpace, x: ArrayLike, xi: ArrayLike, x_des: ArrayLike, xi_des: ArrayLike,
        xidot_des: ArrayLike, state: ArrayLike | None = None,
    ) -> tuple[Array, ...]:  # fmt: skip
        """One evaluation of an object-space controller at a state and reference sample, with its
        state (pi_hat for the adaptive law): its C step on the C backend, its Python reference
        otherwise. Returns the step's outputs (F first)."""
        bound = ctrl.bind(self)
        own = (
            bound.initial_state() if state is None else as_vector(state, len(bound.initial_state()), "state")
        )
        if not self.backend.has(bound.step.name):
            return bound.reference_step(self, x, xi, x_des, xi_des, xidot_des, own)
        sizes = {"x": self.nx, "x_des": self.nx}
        values = [x, xi, x_des, xi_des, xidot_des]
        reference = [as_vector(v, sizes.get(k, self.n), k) for v, k in zip(values, bound.step.inputs)]
        return tuple(self.backend.call_all(bound.step.name, *reference, *bound.step_inputs(own)))

    def internal_wrench(self, x: ArrayLike, wrenches: ArrayLike) -> Array:
        """The internal wrench (object axes) of grasp wrenches (both grasps', stacked)."""
        return self._call("cell_internal_wrench", x, wrenches)
