"""A cell's closed loop with MuJoCo as the plant: both arms from their URDFs by MuJoCo's compiler,
the object a free body, each grasp a weld equality constraint (``coopgen.plants.two_arm_cell``).

Each step coopgen reads MuJoCo's state, the object's pose and twist (its free joint) and the
posture joints, computes the generalized force F of the controller, splits it into every joint's
torque (``CellModel.distribute``, with the commanded internal wrench and the parameters the law
knows), and MuJoCo holds those torques over its RK4 step; the controller's own state advances by
the same step (explicit Euler with the law's projection: a sampled controller). The internal
wrench the object feels is read from the welds' constraint forces (``weld_wrench``), as
``CellModel.internal_wrench`` reads any grasp wrenches.
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..arrays import as_vector
from ..control import NUMPY
from ..errors import InputError
from ..plants.mujoco_cell import BoxBody, TwoArmCell, two_arm_cell, weld_wrench
from ..plants.mujoco_plant import MujocoPlant
from ..plants.mujoco_urdf import import_mujoco
from .control import ObjectSpace
from .geometry import axis_angle, quaternion_matrix
from .reference import PosePath, object_reference
from .simulate import CellLog, arm_quantities, check_reach

if TYPE_CHECKING:
    from .model import CellModel


def locate_urdf(spec: str) -> Path:
    """The file of "package:relative/path.urdf" in the installed package."""
    package, _, file = spec.partition(":")
    try:
        dist = metadata.distribution(package)
    except metadata.PackageNotFoundError:
        raise InputError(f"{spec}: the package {package!r} is not installed") from None
    want = PurePosixPath(file).parts
    hits = [f for f in dist.files or [] if PurePosixPath(str(f)).parts[-len(want) :] == want]
    if len(hits) != 1:
        raise InputError(f"{spec}: {len(hits)} files of {package} end so")
    return Path(str(dist.locate_file(hits[0])))


def box_of(model: CellModel) -> BoxBody:
    """The object as MuJoCo's free body: its mass, CoM and inertia; the display box is the solid
    box with the same principal moments."""
    o = model.cell.object
    i = o.inertia
    tensor = np.array([[i["xx"], i["xy"], i["xz"]], [i["xy"], i["yy"], i["yz"]], [i["xz"], i["yz"], i["zz"]]])
    moments = np.linalg.eigvalsh(tensor)
    edges = [np.sqrt(max(6 * (moments.sum() - 2 * m) / o.mass, 1e-6)) for m in moments]
    return BoxBody(o.mass, tuple(edges), tuple(o.com), tuple(map(tuple, tensor)))


def pose(R: np.ndarray, p: ArrayLike) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R, p
    return out


def rpy_matrix(rpy: ArrayLike) -> np.ndarray:
    r, p, y = (float(v) for v in rpy)
    z, yy, x = np.array([0.0, 0, 1]), np.array([0.0, 1, 0]), np.array([1.0, 0, 0])
    return axis_angle(z, y) @ axis_angle(yy, p) @ axis_angle(x, r)


def mujoco_cell(model: CellModel, dt: float = 1e-3) -> TwoArmCell:
    """The MuJoCo cell of a cell system whose arms are URDFs an installed package ships."""
    arms = model.cell.arms
    missing = [a.name for a in arms if not a.urdf]
    if missing:
        raise InputError(
            f"{model.name}: arm {missing[0]!r} is not a packaged URDF: MuJoCo needs its URDF file"
        )
    bases = [pose(axis_angle(np.array([0.0, 0, 1]), a.base_yaw), a.base_origin) for a in arms]
    grasps = [pose(rpy_matrix(a.grasp.rpy), a.grasp.at) for a in arms]
    o = model.cell.object
    return two_arm_cell(
        locate_urdf(arms[0].urdf),
        locate_urdf(arms[1].urdf),
        bases,
        box_of(model),
        grasps,
        box_pose=pose(rpy_matrix(o.nominal_rpy), o.nominal_origin),
        locks=(dict(arms[0].locks) or None, dict(arms[1].locks) or None),
        tool_frames=(arms[0].tip, arms[1].tip),
        dt=dt,
        gravity=(0.0, 0.0, -model.gravity),
    )


class CellPlant:
    """The MuJoCo cell as the plant of a cell model: state in the model's coordinates."""

    def __init__(self, model: CellModel, dt: float = 1e-3):
        mujoco = import_mujoco()
        self.model, self.mujoco = model, mujoco
        self.cell = mujoco_cell(model, dt)
        self.plant = MujocoPlant(self.cell.model, self.cell.joints)
        box = self.cell.model.joint(self.cell.box_joint)
        self.box_qpos, self.box_dof = int(box.qposadr[0]), int(box.dofadr[0])
        self.posture = []  # the posture joints' places in the cell's joint vector
        for name in model.posture:
            arm, _, joint = name.partition(".")
            prefix = self.cell.prefixes[model.arm_names.index(arm)]
            self.posture.append(self.cell.joints.index(prefix + joint))

    def start(self, x: np.ndarray) -> None:
        """The object at x (at rest), the arms at their joints there."""
        q = np.concatenate(self.model.arm_configurations(x))
        d = self.plant.data
        wxyz = np.array([x[6], x[3], x[4], x[5]]) / np.linalg.norm(x[3:7])
        d.qpos[self.box_qpos : self.box_qpos + 7] = np.concatenate([x[:3], wxyz])
        d.qvel[self.box_dof : self.box_dof + 6] = 0.0
        self.plant.set_state(q, np.zeros(len(q)))

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, xi) of the model from MuJoCo's state: the free joint's quaternion (w, x, y, z) and its
        angular velocity (object axes) put into the model's (x, y, z, w) and world axes."""
        d = self.plant.data
        p = d.qpos[self.box_qpos : self.box_qpos + 3]
        w, qx, qy, qz = d.qpos[self.box_qpos + 3 : self.box_qpos + 7]
        quat = np.array([qx, qy, qz, w])
        R = quaternion_matrix(NUMPY, quat)
        v = d.qvel[self.box_dof : self.box_dof + 3]
        omega = R @ d.qvel[self.box_dof + 3 : self.box_dof + 6]
        q, qd = self.plant.state()
        return np.concatenate([p, quat, q[self.posture]]), np.concatenate([v, omega, qd[self.posture]])

    def grasp_wrenches(self) -> np.ndarray:
        """Both welds' wrenches on the object (force, moment about the grasp point, world axes),
        at the current state."""
        m, d = self.cell.model, self.plant.data
        self.mujoco.mj_forward(m, d)
        return np.concatenate([weld_wrench(m, d, w, self.cell.box_joint) for w in self.cell.welds])


def run_mujoco(
    model: CellModel,
    path: PosePath,
    controller: ObjectSpace,
    duration: float | None = None,
    dt: float = 1e-3,
    internal: ArrayLike = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    internal_gain: float = 0.0,
) -> tuple[CellLog, np.ndarray]:
    """The closed loop on MuJoCo; returns its log and the internal wrench measured at the welds
    (object axes, a row per step).

    Internal-wrench regulation: the split's internal wrench is the command plus the integral of
    ``internal_gain`` (1/s) times the command minus the measured internal wrench (the welds' forces
    stand for wrist force sensors). With 0 it is the command alone, which the object then feels
    exactly only where the law's parameters are the plant's."""
    ctrl = controller.bind(model)
    y = as_vector(internal, 6, "internal")
    T = path.duration + 1.0 if duration is None else float(duration)
    steps = int(round(T / dt))
    t = np.arange(steps + 1) * dt
    ref = object_reference(path, model.x_nominal[7:], t)
    check_reach(model, ref)
    plant = CellPlant(model, dt)
    plant.start(ref.x[0])
    state = ctrl.initial_state()
    n, nx = model.n, model.nx
    X, XI, F, V, measured = np.empty((steps + 1, nx)), np.empty((steps + 1, n)), [], [], []
    states, signals = [], {s.name: [] for s in ctrl.signals}
    pi_law = law_parameters_now(ctrl)
    applied = y.copy()
    for k in range(steps + 1):
        x, xi = plant.state()
        X[k], XI[k] = x, xi
        r = (ref.x[k], ref.xi[k], ref.xidot[k])
        out = ctrl.control(NUMPY, model.Y, x, xi, r, state)
        F.append(out.tau)
        V.append(float(ctrl.lyapunov(NUMPY, model.Lambda(x), x, xi, r, state, model.param_sets["nominal"])))
        for s in ctrl.signals:
            signals[s.name].append(np.asarray(out.signals[s.name]))
        states.append(np.asarray(state, dtype=float).copy())
        measured.append(model.internal_wrench(x, plant.grasp_wrenches()))
        if k == steps:
            break
        if k > 0:  # at k = 0 no torque has acted yet: the welds hold limp arms
            applied = applied + dt * internal_gain * (y - measured[-1])
        tau = np.concatenate(model.distribute(x, xi, out.tau, applied, pi_law(state, out.signals)))
        plant.plant.step(tau)
        if out.rate is not None:
            state = ctrl.project(NUMPY, state + dt * out.rate)
    named = {name: np.array(v) for name, v in signals.items()}
    if ctrl.state is not None:
        named[ctrl.state.name] = np.array(states)
    log = CellLog(
        model.name,
        ctrl.name,
        dt,
        t,
        X,
        XI,
        ref.x,
        ref.xi,
        np.array(F),
        np.array(V),
        np.tile(y, (steps + 1, 1)),
        named,
    )
    arm_quantities(model, log, ctrl)
    return log, np.array(measured)


def law_parameters_now(ctrl: ObjectSpace) -> Any:
    """(state, signals) -> the parameters the law uses now (see ``simulate.law_parameters``)."""
    law = ctrl.law_of
    if ctrl.state is not None and ctrl.state.name == "pi_hat":
        return lambda state, signals: state
    pi0 = np.asarray(law.pi0, dtype=float)  # type: ignore[attr-defined]
    return lambda state, signals: pi0 + signals["u"] if "u" in signals else pi0
