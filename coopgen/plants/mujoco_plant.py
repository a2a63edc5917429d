"""A MuJoCo model stepped as the plant of a discrete controller.

Each step, the controller is asked once for the torque from the state at the start of the step,
tau_k = f(t_k, q_k, q'_k); the torque is written to the joints' motors (``data.ctrl``) and held
over the step by ``mj_step``, whose RK4 uses the same ``ctrl`` in all four stages: a zero-order hold
at the step rate. Torques go through motor actuators rather than ``qfrc_applied`` so that the same
MJCF drives a C program through ``d->ctrl`` and ``qfrc_applied`` stays free for disturbances; for a
motor of gain 1 the two enter the dynamics identically (tested).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .mujoco_urdf import import_mujoco, moving_joint_names

if TYPE_CHECKING:
    import mujoco

Array = NDArray[np.float64]
TorqueLaw = Callable[[float, Array, Array], ArrayLike]
CHECK_EVERY = 100  # steps between health checks in run()
BAD_VALUE_WARNINGS = ("mjWARN_BADCTRL", "mjWARN_BADQACC", "mjWARN_BADQPOS", "mjWARN_BADQVEL")


@dataclass
class PlantLog:
    """One run; row k is t_k = t_0 + k dt, k = 0..N. ``tau[k]`` is held over [t_k, t_k + dt); the
    last row is the controller's answer at the final state (never applied). ``qpos``/``qvel`` are
    MuJoCo's whole state (e.g. with a free object's pose), in MuJoCo's own order."""

    joint_names: tuple[str, ...]
    dt: float
    t: Array
    q: Array
    qd: Array
    tau: Array
    qpos: Array
    qvel: Array


@dataclass(frozen=True)
class JointSlot:
    """Where one controlled joint lives in MuJoCo's arrays."""

    qpos: int
    dof: int
    actuator: int


def joint_motor(model: mujoco.MjModel, joint: int) -> int:
    """The index of the gain-1 motor acting on ``joint`` alone, or -1."""
    mujoco = import_mujoco()
    for a in range(model.nu):
        if (
            int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
            and model.actuator_trnid[a, 0] == joint
            and model.actuator_gear[a, 0] == 1.0
            and int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
            and model.actuator_gainprm[a, 0] == 1.0
            and int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
            and int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE)
        ):
            return a
    return -1


class MujocoPlant:
    """``model`` stepped at its own ``opt.timestep``; ``joints`` are the controlled joints in the
    controller's order (default: every hinge and slide joint in MuJoCo's order). ``joint_map``
    says where each lives in MuJoCo's qpos, qvel and ctrl."""

    def __init__(self, model: mujoco.MjModel, joints: Sequence[str] | None = None):
        mujoco = import_mujoco()
        self.model = model
        self.data = mujoco.MjData(model)
        self.joint_names = tuple(joints) if joints is not None else tuple(moving_joint_names(model))
        moving = {int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)}
        slots = []
        for name in self.joint_names:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0 or int(model.jnt_type[j]) not in moving:
                raise ValueError(f"joints: {name!r} is not a hinge or slide joint of the model")
            a = joint_motor(model, j)
            if a < 0:
                raise ValueError(f"joints: {name!r} has no motor of gain 1 acting on it alone")
            slots.append(JointSlot(int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]), a))
        self.joint_map: dict[str, JointSlot] = dict(zip(self.joint_names, slots))
        self._qpos = np.array([s.qpos for s in slots], dtype=int)
        self._dof = np.array([s.dof for s in slots], dtype=int)
        self._act = np.array([s.actuator for s in slots], dtype=int)
        self.n = len(slots)

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    def set_state(self, q: ArrayLike, qd: ArrayLike, t: float = 0.0) -> None:
        """Set the controlled joints (the rest of the state is left as it is), zero the controls,
        forget earlier bad-value warnings, and run mj_forward."""
        mujoco = import_mujoco()
        self.data.qpos[self._qpos] = self._vector(q, "q")
        self.data.qvel[self._dof] = self._vector(qd, "qd")
        self.data.time = float(t)
        self.data.ctrl[:] = 0.0
        for kind in BAD_VALUE_WARNINGS:
            self.data.warning[int(getattr(mujoco.mjtWarning, kind))].number = 0
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[Array, Array]:
        """(q, q') of the controlled joints, in the controller's order."""
        return self.data.qpos[self._qpos].copy(), self.data.qvel[self._dof].copy()

    def step(self, tau: ArrayLike) -> None:
        """One mj_step with ``tau`` on the motors; see :meth:`check_health`."""
        mujoco = import_mujoco()
        self.data.ctrl[self._act] = self._vector(tau, "tau")
        mujoco.mj_step(self.model, self.data)
        self.check_health()

    def run(self, law: TorqueLaw, steps: int, *, forward: bool = False) -> PlantLog:
        """``steps`` steps under tau_k = law(t_k, q_k, q'_k), from the current state. After mj_step
        with RK4, ``data``'s derived quantities (poses, qfrc_bias, efc_force) are those of RK4's
        last stage, not of the new state; ``forward=True`` runs mj_forward before each call of the
        law so that a law reading ``self.data`` sees the state it is given. A law whose
        answer is not n numbers raises ValueError; a bad value (see :meth:`check_health`, run every
        CHECK_EVERY steps and at the end) raises FloatingPointError."""
        mujoco = import_mujoco()
        if steps < 1:
            raise ValueError(f"steps: expected a positive number of steps, got {steps!r}")
        m, d, n = self.model, self.data, self.n
        t = np.empty(steps + 1)
        q, qd, tau = (np.empty((steps + 1, n)) for _ in range(3))
        qpos, qvel = np.empty((steps + 1, m.nq)), np.empty((steps + 1, m.nv))
        step, iq, iv, ia = mujoco.mj_step, self._qpos, self._dof, self._act
        for k in range(steps + 1):
            t[k], qpos[k], qvel[k] = d.time, d.qpos, d.qvel
            qk, qdk = qpos[k, iq], qvel[k, iv]  # fancy indexing copies: the law may keep them
            q[k], qd[k] = qk, qdk
            if forward:
                mujoco.mj_forward(m, d)
            out = law(t[k], qk, qdk)
            if np.shape(out) != (n,):
                raise ValueError(f"law: expected {n} torques at t = {t[k]:.6g} s, got shape {np.shape(out)}")
            tau[k] = out
            if k < steps:
                d.ctrl[ia] = tau[k]
                step(m, d)
                if k % CHECK_EVERY == 0 or k == steps - 1:
                    self.check_health()
        return PlantLog(self.joint_names, self.dt, t, q, qd, tau, qpos, qvel)

    def check_health(self) -> None:
        """Raise FloatingPointError if MuJoCo has met a bad value since the last reset: it zeroes
        every control when one is NaN or beyond 1e10 (so a torque would be lost silently), and
        warns of huge or non-finite accelerations, positions or velocities."""
        mujoco = import_mujoco()
        d = self.data
        for kind in BAD_VALUE_WARNINGS:
            if d.warning[int(getattr(mujoco.mjtWarning, kind))].number:
                raise FloatingPointError(f"MuJoCo reported {kind} by t = {d.time:.6g} s")
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            raise FloatingPointError(f"MuJoCo state turned non-finite by t = {d.time:.6g} s")

    def _vector(self, x: ArrayLike, name: str) -> Array:
        arr = np.asarray(x, dtype=float).reshape(-1)
        if arr.shape != (self.n,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: expected {self.n} finite numbers, got {np.asarray(x).tolist()!r}")
        return arr


def save_model(model: mujoco.MjModel, path: str | Path) -> Path:
    """Write ``model`` as MuJoCo's binary MJB (exact, for mj_loadModel of the same MuJoCo version;
    MuJoCo's MJCF writer keeps 6 significant digits, so a C program loading MJCF text runs a
    model that differs by about 1e-6 relative)."""
    mujoco: Any = import_mujoco()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mujoco.mj_saveModel(model, str(path), None)
    return path
