"""Where a default scenario starts and which path it takes, found from the model alone.

The start is the best of a fixed, seeded set of configurations inside the joint limits (and the
middle of the ranges): best by the product of the tool Jacobian's manipulability (relative to the
best found), the smallest eigenvalue of the unit-diagonal inertia D^-1/2 H D^-1/2 (joints that
move nearly the same inertia make the loops stiff) and the distance to the nearest limit; the
tool at least a fifth of the reach above the base. From there the path is a short line (a tenth
of the reach) with, for an arm of six or more joints, a turn of ``TURN`` rad of the tool: the
first direction whose plan stays inside every limit without damping wins.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..sim import reference_times
from ..tasks.joint_paths import JointPath, joint_path_reference
from ..tasks.limits import check_joint_limits
from ..tasks.paths import LinePath, QuinticTimeLaw
from ..tasks.planner import plan_reference
from ..tasks.pose import PosePath
from ..tasks.reference import JointReference, TrajectoryError

if TYPE_CHECKING:
    from ..model import Model

Array = NDArray[np.float64]
CANDIDATES = 2000
SEED = 0
TURN = 0.3  # rad, about the tool's (1, 1, 1) axis
REACH_FRACTION = 0.1
JOINT_STEP = 0.4  # rad: the default joint path's move, alternating in sign
T = 2.0  # s, the motion; the scenario runs one more second
DIRECTIONS = [
    (1, 1, 1),
    (1, -1, 1),
    (-1, 1, 1),
    (-1, -1, 1),
    (1, 1, -1),
    (1, -1, -1),
    (-1, 1, -1),
    (-1, -1, -1),
]
TRIES = 12  # start candidates tried


def _ranges(model: Model) -> tuple[Array, Array]:
    lim = model.limits
    return np.maximum(lim.lower, -np.pi), np.minimum(lim.upper, np.pi)


def candidates(model: Model, rows: int) -> tuple[list[Array], float]:
    """Start configurations, best first, and the reach (the farthest tool point among them)."""
    lo, hi = _ranges(model)
    rng = np.random.default_rng(SEED)
    Q = np.vstack([(lo + hi) / 2, lo + (hi - lo) * rng.random((CANDIDATES, model.n))])
    N, n = len(Q), model.n
    J = np.asarray(model.backend.casadi_function("tool_jacobian").map(N)(Q.T).full())
    J = J.reshape(6, N, n).transpose(1, 0, 2)[:, :rows]
    gram = J @ J.transpose(0, 2, 1) if n >= rows else J.transpose(0, 2, 1) @ J
    w = np.sqrt(np.abs(np.linalg.det(gram)))
    H = np.asarray(model.backend.casadi_function("H").map(N)(Q.T, model.param_sets["nominal"]).full())
    H = H.reshape(n, N, n).transpose(1, 0, 2)
    d = np.sqrt(np.einsum("kii->ki", H))
    nu = np.linalg.eigvalsh(H / (d[:, :, None] * d[:, None, :]))[:, 0]
    margin = np.min(np.minimum(Q - lo, hi - Q) / ((hi - lo) / 2), axis=1)
    P = np.asarray(model.backend.casadi_function("tool_position").map(N)(Q.T).full()).T
    reach = float(np.linalg.norm(P, axis=1).max())
    score = w / max(w.max(), 1e-300) * nu * np.minimum(1.0, 4 * margin) * (P[:, 2] > 0.2 * reach)
    order = np.argsort(-score, kind="stable")
    if model.is_cooperative:  # the nominal pose is the one known to close every arm's chain
        return [model.q_nominal], float(np.linalg.norm(model.tool_position(model.q_nominal)))
    return [Q[k] for k in order if score[k] > 0], reach


def default_path(model: Model) -> tuple[dict[str, Any], JointReference]:
    """The [path] table of a default scenario and its reference (planned at 1 ms)."""
    grid = reference_times(T + 1.0, 2e-3)[1]
    if model.n < 3:
        lo, hi = _ranges(model)
        q0 = (lo + hi) / 2
        step = JOINT_STEP * (-1.0) ** np.arange(model.n)
        table = {"kind": "joint", "points": [q0.tolist(), (q0 + step).tolist()], "segment": T}
        ref = joint_path_reference(model, JointPath(np.array(table["points"]), segment=T), grid)
        check_joint_limits(model, ref, "joint")
        return table, ref
    rows = 6 if model.n >= 6 else 3
    starts, reach = candidates(model, rows)
    length = max(round(REACH_FRACTION * reach, 2), 0.01)
    failures = []
    for q0 in starts[:TRIES]:
        q0 = np.round(q0, 3)
        R0 = model.tool_pose(q0)[1]
        for d in DIRECTIONS:
            offset = np.round(length * np.asarray(d, float) / np.sqrt(3), 4)
            table = _table(q0, offset, R0, rows)
            try:
                ref = _plan(model, table, grid)
            except ValueError as exc:
                failures.append(str(exc))
                continue
            return table, ref
    raise InputError(
        f"{model.name!r}: no default path found from {TRIES} start configurations; the last failure: "
        f"{failures[-1] if failures else 'no configuration inside the limits'}"
    )


def _table(q0: Array, offset: Array, R0: Array, rows: int) -> dict[str, Any]:
    table: dict[str, Any] = {
        "kind": "line",
        "relative": True,
        "p1": [0.0, 0.0, 0.0],
        "p2": offset.tolist(),
        "q_start": q0.tolist(),
        "T": T,
    }
    if rows == 6:
        axis = R0 @ np.ones(3) / np.sqrt(3)
        table.update(orientation="turn", rotation=np.round(TURN * axis, 4).tolist())
    return table


def _plan(model: Model, table: dict[str, Any], grid: Array) -> JointReference:
    q0 = np.asarray(table["q_start"])
    p0 = model.tool_position(q0)
    line = LinePath(p0 + table["p1"], p0 + table["p2"])
    path = PosePath(line, np.asarray(table["rotation"]), name="line pose") if "rotation" in table else line
    ref = plan_reference(model, path, grid, QuinticTimeLaw(table["T"]), q_start=q0)
    if np.any(getattr(ref, "damping", np.zeros(1)) > 0):
        raise TrajectoryError("damped near a singularity", 0.0, p0)
    check_joint_limits(model, ref, "line")
    if model.is_cooperative:
        for k in np.linspace(0, len(ref.t) - 1, 40).astype(int):
            model.arm_configurations(ref.q[k])  # raises where an arm cannot keep its contact
    return ref
