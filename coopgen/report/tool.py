"""The tool's pose along a run and against the reference: positions, orientations (rotation
matrices and unit quaternions), the errors between them, and a cooperative system's object."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..tasks import so3

if TYPE_CHECKING:
    from ..model import Model
    from ..sim import SimulationLog
    from ..tasks.reference import JointReference

Array = NDArray[np.float64]


@dataclass
class ToolTrack:
    """Per log row: the tool's actual and reference pose, and the errors (m, rad)."""

    p: Array  # (N, 3)
    R: Array  # (N, 3, 3)
    p_des: Array
    R_des: Array
    position_error: Array  # (N,) |p_des - p|
    angle_error: Array  # (N,) angle of R_des against R
    orientation_task: bool  # whether the reference prescribes the orientation
    object_p: Array | None = None  # a cooperative system's object origin (arm 1's base frame)
    object_p_des: Array | None = None


def poses(model: Model, q: Array) -> tuple[Array, Array]:
    """Tool positions (N, 3) and rotations (N, 3, 3) at the rows of ``q``, in one CasADi call."""
    N = len(q)
    if N == 0:
        return np.zeros((0, 3)), np.zeros((0, 3, 3))
    p, R = model.backend.casadi_function("tool_pose").map(N)(q.T)
    return np.asarray(p.full()).T, np.asarray(R.full()).reshape(3, N, 3).transpose(1, 0, 2)


def track(model: Model, log: SimulationLog, ref: JointReference) -> ToolTrack:
    """The tool along ``log`` and along ``ref`` (sampled at the log's steps)."""
    p, R = poses(model, log.q)
    k = len(log.t)
    R_ref = getattr(ref, "R", None)
    if R_ref is not None:
        p_des, R_des = ref.p[::2][:k], R_ref[::2][:k]
    else:
        p_des, R_des = poses(model, log.q_des)
        p_des = ref.p[::2][:k] if ref.p.shape == (len(ref.t), 3) and np.all(np.isfinite(ref.p)) else p_des
    out = ToolTrack(
        p, R, p_des, R_des, np.linalg.norm(p_des - p, axis=1), np.asarray(so3.angle_between(R_des, R)),
        R_ref is not None,
    )  # fmt: skip
    if model.is_cooperative:
        out.object_p = object_origin(model, p, R)
        out.object_p_des = object_origin(model, *poses(model, log.q_des))
    return out


def object_origin(model: Model, p: Array, R: Array) -> Array:
    """The object's origin in arm 1's base frame: it keeps its nominal offset from arm 1's tool
    point, turning with the tool when the object turns (a rigid grasp), not when it translates."""
    coop = model.info.cooperative
    assert coop is not None
    q0 = model.q_nominal
    p0, R0 = model.tool_pose(q0)
    offset = p0 - (np.asarray(coop.object.nominal_origin) - np.asarray(coop.arms[0].base_origin))
    if coop.object.motion == "translation":
        return p - offset
    return p - np.einsum("kij,jl,l->ki", R, R0.T, offset)


def quaternions(R: Array) -> Array:
    """Unit quaternions (w, x, y, z), w >= 0, of rotation matrices (N, 3, 3) (Shepperd's method:
    the largest of the four candidates' divisors keeps it accurate)."""
    t = np.trace(R, axis1=1, axis2=2)
    cand = np.stack([t, R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    k = np.argmax(cand, axis=1)
    out = np.empty((len(R), 4))
    for i in range(4):
        rows = k == i
        M = R[rows]
        if i == 0:
            s = 2 * np.sqrt(1 + t[rows])
            q = [
                s / 4,
                (M[:, 2, 1] - M[:, 1, 2]) / s,
                (M[:, 0, 2] - M[:, 2, 0]) / s,
                (M[:, 1, 0] - M[:, 0, 1]) / s,
            ]
        else:
            a, b, c = i - 1, i % 3, (i + 1) % 3
            s = 2 * np.sqrt(1 + M[:, a, a] - M[:, b, b] - M[:, c, c])
            vec = [None, None, None]
            vec[a] = s / 4
            vec[b] = (M[:, b, a] + M[:, a, b]) / s
            vec[c] = (M[:, c, a] + M[:, a, c]) / s
            q = [(M[:, c, b] - M[:, b, c]) / s, *vec]
        out[rows] = np.stack(q, axis=1)
    return out * np.where(out[:, :1] < 0, -1.0, 1.0)
