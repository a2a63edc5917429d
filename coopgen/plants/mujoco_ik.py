"""Joint angles that put a site of a MuJoCo model at a given pose: damped Gauss-Newton on MuJoCo's
own forward kinematics and site Jacobian (so the answer is consistent with the model it will run
in, to the solver's tolerance)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .mujoco_urdf import import_mujoco

if TYPE_CHECKING:
    import mujoco

Array = NDArray[np.float64]


def site_pose_error(model: mujoco.MjModel, data: mujoco.MjData, site: int, target: Array) -> Array:
    """(position error, rotation vector of R_target R_site^T), both in world axes: the twist that
    takes the site to ``target`` (4x4)."""
    mujoco = import_mujoco()
    rel = target[:3, :3] @ data.site_xmat[site].reshape(3, 3).T
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rel.reshape(-1))
    rotvec = np.empty(3)
    mujoco.mju_quat2Vel(rotvec, quat, 1.0)
    return np.concatenate([target[:3, 3] - data.site_xpos[site], rotvec])


def solve_site_pose(
    model: mujoco.MjModel,
    site: str,
    target: ArrayLike,
    joints: Sequence[str],
    q0: ArrayLike,
    *,
    qpos: ArrayLike | None = None,
    tol: float = 1e-12,
    max_iter: int = 200,
    damping: float = 1e-8,
) -> Array:
    """Values of ``joints`` (in that order, starting from ``q0``) that put ``site`` at ``target``
    (a 4x4 pose in world), the other joints held at ``qpos`` (default the model's qpos0). Raises
    ValueError when the pose error (m and rad) does not fall below ``tol``."""
    mujoco = import_mujoco()
    pose = np.asarray(target, dtype=float)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ValueError(f"target: expected a finite 4x4 pose, got shape {pose.shape}")
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise ValueError(f"site: no site named {site!r}")
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in joints]
    if min(ids, default=-1) < 0:
        raise ValueError(f"joints: not all of {list(joints)} are joints of the model")
    qadr = np.array([model.jnt_qposadr[j] for j in ids])
    dofs = np.array([model.jnt_dofadr[j] for j in ids])
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0 if qpos is None else np.asarray(qpos, dtype=float)
    data.qpos[qadr] = np.asarray(q0, dtype=float)
    jacp, jacr = np.empty((3, model.nv)), np.empty((3, model.nv))
    err = np.inf
    for _ in range(max_iter):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        e = site_pose_error(model, data, sid, pose)
        err = float(np.abs(e).max())
        if err < tol:
            return data.qpos[qadr].copy()
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        J = np.vstack([jacp, jacr])[:, dofs]
        data.qpos[qadr] += J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), e)
    raise ValueError(f"target: site {site!r} did not reach the pose (error {err:.3g} after {max_iter} steps)")
