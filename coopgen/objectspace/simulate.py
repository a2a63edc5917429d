"""A cell's closed loop with the cell's own model as the plant: fixed-step RK4 on
z = (x, xi, the controller's state), x' = pose_rate(x, xi), xi' = Lambda^-1 (F - mu xi - g) with the
plant's parameters, F from an :class:`~coopgen.objectspace.control.ObjectSpace` controller. After
each step the quaternion is scaled back to unit length (the flow keeps its length; RK4 does to
O(dt^5)) and the controller's state is projected as the law says.

Two engines run the same loop: the cell's whole-run C (``<prefix>_object_simulate_<law>``, one
call per run, on a model loaded with ``backend="c"``), and CasADi, where one RK4 step is one graph
of the saved Functions (the controller's regressor, the forward dynamics, the pose rate),
evaluated for chunks of steps with ``mapaccum``. Every arm's joints and torques follow from the
logged states: the wrench split of ``CellModel.distribute`` with the commanded internal wrench.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arrays import as_vector
from ..backends.c import ERR_NO_CLOSURE
from ..control import CASADI, NUMPY, resolve_parameters
from ..errors import InputError
from ..sim.simulate import MAX_STEPS
from .control import ObjectSpace, object_simulation
from .geometry import quaternion_matrix
from .model import CLOSURE_TOL
from .reference import ObjectReference, PosePath, object_reference

if TYPE_CHECKING:
    from .model import CellModel

Array = NDArray[np.float64]
CHUNK = 500


@dataclass
class CellLog:
    """One run, a row per step t_k = k dt."""

    system: str
    controller: str
    dt: float
    t: Array
    x: Array
    xi: Array
    x_des: Array
    xi_des: Array
    F: Array  # generalized force over [t_k, t_k + dt)
    V: Array  # the controller's Lyapunov function at t_k
    internal: Array  # the commanded internal wrench (object axes)
    signals: dict[str, Array] = field(default_factory=dict)
    q_arms: Array | None = None  # every arm's joints (arm after arm)
    tau_arms: Array | None = None  # every arm's joint torques
    wrenches: Array | None = None  # every grasp's wrench on the object (world axes)

    def __getattr__(self, name: str) -> Any:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(f"{type(self).__name__} has no field or signal {name!r}")

    @property
    def position_error(self) -> Array:
        """p_d - p (m), world axes."""
        return self.x_des[:, :3] - self.x[:, :3]

    @property
    def orientation_error(self) -> Array:
        """The angle (rad) of R_d R^T, as a rotation vector in world axes."""
        out = np.zeros((len(self.t), 3))
        for k, (xa, xb) in enumerate(zip(self.x_des, self.x)):
            E = quaternion_matrix(NUMPY, xa[3:7]) @ quaternion_matrix(NUMPY, xb[3:7]).T
            angle = np.arccos(np.clip((np.trace(E) - 1) / 2, -1, 1))
            v = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
            out[k] = v * (angle / (2 * np.sin(angle))) if angle > 1e-12 else v / 2
        return out

    def metrics(self) -> dict[str, float]:
        ep, er = self.position_error, self.orientation_error
        return {
            "max_position_error_mm": float(1e3 * np.linalg.norm(ep, axis=1).max()),
            "rms_position_error_mm": float(1e3 * np.sqrt(np.mean(np.sum(ep**2, axis=1)))),
            "max_orientation_error_deg": float(np.degrees(np.linalg.norm(er, axis=1).max())),
            "final_position_error_mm": float(1e3 * np.linalg.norm(ep[-1])),
            "max_joint_torque_Nm": float(np.abs(self.tau_arms).max())
            if self.tau_arms is not None
            else np.nan,
        }


def step_function(
    model: CellModel, ctrl: ObjectSpace, plant_pi: Array, dt: float, sampled: bool
) -> ca.Function:
    """(z, reference at t, t + dt/2, t + dt) -> (z at t + dt, F and V and the signals at t).
    ``sampled``: F and the controller state's rate are those at t, held over the step."""
    nx, n = model.nx, model.n
    Y = model.backend.casadi_function("cell_regressor")
    FD = model.backend.casadi_function("cell_forward_dynamics")
    rate = model.backend.casadi_function("cell_pose_rate")
    Lam = model.backend.casadi_function("cell_inertia")
    nc = len(ctrl.initial_state())
    z = ca.MX.sym("z", nx + n + nc)
    width = nx + 2 * n
    ref = ca.MX.sym("ref", 3 * width)
    refs = [
        (
            ref[j * width : j * width + nx],
            ref[j * width + nx : j * width + nx + n],
            ref[j * width + nx + n : (j + 1) * width],
        )
        for j in range(3)
    ]
    pi = ca.DM(plant_pi)

    now = ctrl.control(CASADI, Y, z[:nx], z[nx : nx + n], refs[0], z[nx + n :])

    def rhs(state: Any, j: int) -> tuple[Any, Any]:
        x, xi, c = state[:nx], state[nx : nx + n], state[nx + n :]
        out = now if sampled else ctrl.control(CASADI, Y, x, xi, refs[j], c)
        parts = [rate(x, xi), FD(x, xi, out.tau, pi)] + ([out.rate] if nc else [])
        return ca.vertcat(*parts), out

    k1, _ = rhs(z, 0)
    k2, _ = rhs(z + dt / 2 * k1, 1)
    k3, _ = rhs(z + dt / 2 * k2, 1)
    k4, _ = rhs(z + dt * k3, 2)
    z_next = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    quat = z_next[3:7] / ca.norm_2(z_next[3:7])
    parts = [z_next[:3], quat, z_next[7 : nx + n]]
    if nc:
        parts.append(ctrl.project(CASADI, z_next[nx + n :]))
    x0, xi0, c0 = z[:nx], z[nx : nx + n], z[nx + n :]
    V = ctrl.lyapunov(CASADI, Lam(x0, pi), x0, xi0, refs[0], c0, pi)
    signals = [now.signals[s.name] for s in ctrl.signals]
    names = ["z_next", "F", "V"] + [s.name for s in ctrl.signals]
    return ca.Function("cell_step", [z, ref], [ca.vertcat(*parts), now.tau, V, *signals], ["z", "ref"], names)


def simulate_cell(
    model: CellModel,
    path: PosePath,
    controller: ObjectSpace,
    plant: str | ArrayLike = "nominal",
    duration: float | None = None,
    dt: float = 1e-3,
    internal: ArrayLike = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    x0: ArrayLike | None = None,
    progress: Callable[[float], None] | None = None,
    sampled: bool = False,
    engine: str = "auto",
) -> CellLog:
    """Run ``controller`` on ``model`` (the plant: the model with parameters ``plant``) along
    ``path`` from rest on the reference (or from ``x0``), for ``duration`` s (default: the path's
    and one more second). The postures are held at the model's nominal ones. ``sampled``: the
    controller runs once per step and its output is held over the step (as on MuJoCo, or a
    controller at 1/dt Hz); otherwise at every RK4 stage. ``engine``: "c" (the cell's whole-run
    C, ``<prefix>_object_simulate_<law>``, on a model loaded with ``backend="c"``), "casadi", or
    "auto" (the C when it can)."""
    if not isinstance(controller, ObjectSpace):
        raise InputError("controller: expected a coopgen.objectspace.ObjectSpace(...) controller")
    ctrl = controller.bind(model)
    chosen = cell_engine(model, ctrl, engine)
    plant_pi = resolve_parameters(model, plant, "plant")
    T = path.duration + 1.0 if duration is None else float(duration)
    steps = int(round(T / dt))
    if not (np.isfinite(dt) and dt > 0 and steps >= 1 and abs(steps * dt - T) < 1e-9 * T):
        raise InputError(f"dt, duration: {T!r} s is not a positive whole number of steps dt = {dt!r} s")
    if steps > MAX_STEPS:
        raise InputError(
            f"dt, duration: {T!r} s / {dt!r} s is {steps} steps, more than {MAX_STEPS} in one run (the log "
            "keeps every step): take a larger dt or a shorter duration"
        )
    y = as_vector(internal, 6, "internal")
    grid = np.arange(2 * steps + 1) * (dt / 2)
    ref = object_reference(path, model.x_nominal[7:], grid)
    check_reach(model, ref)
    start = ref.x[0] if x0 is None else as_vector(x0, model.nx, "x0").copy()
    start[3:7] /= np.linalg.norm(start[3:7])  # both engines keep the quaternion at unit length
    loop = c_loop if chosen == "c" else casadi_loop
    run = loop(model, ctrl, plant_pi, dt, steps, ref, start, sampled, progress)
    log = CellLog(
        system=model.name,
        controller=ctrl.name,
        dt=dt,
        t=grid[::2],
        x_des=ref.x[::2],
        xi_des=ref.xi[::2],
        internal=np.tile(y, (steps + 1, 1)),
        **run,
    )
    arm_quantities(model, log, ctrl)
    return log


ENGINES = ("auto", "c", "casadi")
REACH_CHECK = 0.01  # s: the reference's poses are checked to be in reach this often


def check_reach(model: CellModel, ref: ObjectReference) -> None:
    """An :class:`InputError` naming the first time the reference's pose is out of the cell's reach
    (checked every REACH_CHECK s and at the end), before any run."""
    stride = max(1, int(round(REACH_CHECK / max(ref.t[1] - ref.t[0], 1e-12)))) if len(ref.t) > 1 else 1
    rows = np.unique(np.r_[np.arange(0, len(ref.t), stride), len(ref.t) - 1])
    error = np.abs(batch(model, "cell_closure", ref.x[rows])[0]).max(axis=1)
    bad = np.flatnonzero(~(error <= CLOSURE_TOL))
    if len(bad):
        k = rows[bad[0]]
        raise InputError(
            f"path: the object's pose at t = {ref.t[k]:.3f} s, {np.round(ref.x[k, :3], 4).tolist()} m, is "
            f"out of the cell's reach (grasp error {error[bad[0]]:.3g}): the arms cannot hold both grasps"
        )


def cell_engine(model: CellModel, ctrl: ObjectSpace, engine: str) -> str:
    """The engine that runs: "c" or "casadi" (``engine`` "auto" picks the C when it can)."""
    if engine not in ENGINES:
        raise InputError(f"engine: {engine!r} is not one of {', '.join(ENGINES)}")
    spec, _ = object_simulation(type(ctrl.law_of))
    why = ctrl.law_of.c_unsupported()
    if why is None and not (model.backend.name == "c" and model.backend.has(spec.name)):
        why = f"the model is loaded with backend {model.backend.name!r} (load it with backend='c')"
    if engine == "c" and why is not None:
        raise InputError(f"engine: 'c' cannot run {ctrl.name} on {model.name}: {why}")
    if engine == "auto":
        return "casadi" if why is not None else "c"
    return engine


def c_loop(
    model: CellModel, ctrl: ObjectSpace, plant_pi: Array, dt: float, steps: int, ref: ObjectReference,
    start: Array, sampled: bool, progress: Callable[[float], None] | None,
) -> dict[str, Any]:  # fmt: skip
    """The run in the cell's C: one call, logged at every step."""
    spec, _ = object_simulation(type(ctrl.law_of))
    own = ctrl.step_inputs(ctrl.initial_state())
    code, outs = model.backend.run(  # type: ignore[attr-defined]
        spec.name, start, np.zeros(model.n), *own, ref.x, ref.xi, ref.xidot, plant_pi, dt, steps, 1, sampled
    )
    if code != 0:
        why = "left the cell's workspace" if code == ERR_NO_CLOSURE else "became non-finite"
        raise FloatingPointError(
            f"{model.name}/{ctrl.name}: the state {why} by t = {outs[-1] * dt:.3f} s (C error {code})"
        )
    if progress is not None:
        progress(1.0)
    found = dict(zip(spec.outputs, outs))
    names = ([ctrl.state.name] if ctrl.state is not None else []) + [s.name for s in ctrl.signals]
    return {
        "x": found["log_x"],
        "xi": found["log_xi"],
        "F": found["log_F"],
        "V": found["log_V"],
        "signals": {name: found[f"log_{name}"] for name in names},
    }


def casadi_loop(
    model: CellModel, ctrl: ObjectSpace, plant_pi: Array, dt: float, steps: int, ref: ObjectReference,
    start: Array, sampled: bool, progress: Callable[[float], None] | None,
) -> dict[str, Any]:  # fmt: skip
    """The run as CasADi graphs: ``step_function`` folded over chunks of steps (``mapaccum``)."""
    R = np.hstack([ref.x, ref.xi, ref.xidot])
    z = np.concatenate([start, np.zeros(model.n), ctrl.initial_state()])
    step = step_function(model, ctrl, plant_pi, dt, sampled)
    rows = np.hstack([R[0:-1:2], R[1::2], R[2::2]])
    fold = step.mapaccum("cell_loop", min(CHUNK, steps), [0], [0])
    Z, F, V, sig = [z[None, :]], [], [], [[] for _ in ctrl.signals]
    for k0 in range(0, steps, CHUNK):
        k1 = min(k0 + CHUNK, steps)
        block = (
            np.pad(rows[k0:k1], ((0, CHUNK - (k1 - k0)), (0, 0)), mode="edge")
            if steps > CHUNK
            else rows[k0:k1]
        )
        out = [np.asarray(o.full()) for o in fold(z, block.T)]
        keep = k1 - k0
        Z.append(out[0][:, :keep].T)
        F.append(out[1][:, :keep].T)
        V.append(out[2][0, :keep])
        for i in range(len(sig)):
            sig[i].append(out[3 + i][:, :keep].T)
        z = Z[-1][-1]
        if not np.all(np.isfinite(z)):
            raise FloatingPointError(
                f"{model.name}/{ctrl.name}: the state became non-finite by t = {k1 * dt:.3f} s"
            )
        if progress is not None:
            progress(k1 / steps)
    Z = np.vstack(Z)
    last = step(Z[-1], np.concatenate([R[-1]] * 3))
    F.append(np.asarray(last[1].full()).T)
    V.append(np.asarray(last[2].full()).ravel())
    signals = {
        s.name: np.vstack(parts + [np.asarray(last[3 + i].full()).T])
        for i, (s, parts) in enumerate(zip(ctrl.signals, sig))
    }
    nx, n = model.nx, model.n
    if ctrl.state is not None:
        signals = {ctrl.state.name: Z[:, nx + n :], **signals}
    x, xi = Z[:, :nx], Z[:, nx : nx + n]
    return {"x": x, "xi": xi, "F": np.vstack(F), "V": np.concatenate(V), "signals": signals}


def batch(model: CellModel, name: str, *columns: Array) -> list[Array]:
    """Every output of a contract function at the rows of its arguments (a row per state; a 1-D
    argument is the same at every row): a loop of C calls on the C backend, else the saved
    Function's ``map``."""
    count = len(columns[0])
    if model.backend.name == "c":
        rows = [[c[k] if c.ndim == 2 else c for c in columns] for k in range(count)]
        outs = [model.backend.call_all(name, *row) for row in rows]
        return [np.array([np.ravel(o[i]) for o in outs]) for i in range(len(outs[0]))]
    f = model.backend.casadi_function(name)
    args = [ca.DM(c.T) if c.ndim == 2 else ca.repmat(ca.DM(c), 1, count) for c in columns]
    return [np.asarray(o.full()).T for o in f.map(count).call(args)]


def law_parameters(ctrl: ObjectSpace, signals: dict[str, Array], steps: int) -> Array:
    """The parameters the law uses at each step (its model of the plant): the adaptive law's
    estimate, the robust law's pi0 + u, the fixed pi0 of computed torque."""
    if "pi_hat" in signals:
        return signals["pi_hat"]
    pi0 = np.tile(np.asarray(ctrl.law_of.pi0, dtype=float), (steps, 1))  # type: ignore[attr-defined]
    return pi0 + signals["u"] if "u" in signals else pi0


def arm_quantities(model: CellModel, log: CellLog, ctrl: ObjectSpace) -> None:
    """Every arm's joints, and the joint torques and grasp wrenches of the controller's split of F
    (with the parameters it knows) and the commanded internal wrench, along the run."""
    log.q_arms = batch(model, "cell_arm_configurations", log.x)[0]
    pi = law_parameters(ctrl, log.signals, len(log.t))
    tau, wrenches = batch(model, "cell_distribute", log.x, log.xi, log.F, log.internal, pi)
    log.tau_arms, log.wrenches = tau, wrenches
