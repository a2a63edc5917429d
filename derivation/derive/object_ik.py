"""Each arm's joints from the object's pose: inverse kinematics as a fixed program of Newton steps
in CasADi SX (so it serialises and prints to C, as the follower arm's in ``followers.py``).

The configuration is x = (p_o, quaternion (x, y, z, w) world <- object, s): the object frame's
origin, its orientation and the posture joints (a redundant arm's joints that are coordinates of
the cell). Arm i's tool frame must sit at the grasp: p_w(q_i) = p_o + R_o a_i and, for a rigid
grasp, R_w(q_i) = R_o R_g,i (a point contact constrains the position only). Its posture joints are
set to their entries of s, and its other joints solve those 6 (or 3) equations, which is locally
unique where the square matrix [J_w rows; posture rows] is regular.

Newton from a fixed start reaches the intended branch only near it, so the program follows a path:
the pose moves from the nominal x_nom to x in ``STAGES`` equal stages (position and posture
linearly, the quaternion by normalised linear interpolation on the nominal's hemisphere), with
``STEPS`` Newton steps per stage from the previous stage's joints, then ``FINAL_STEPS`` more at x.
Each step solves with the geometric Jacobian for the error [p_t - p; 1/2 vee(R_t R^T - R R_t^T)],
which vanishes to third order with the angle, so convergence stays quadratic. The result is the
branch that the path from the nominal pose reaches; ``closure_residual`` says whether it closed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .object_arm import ArmBlocks

STAGES = 6
STEPS = 2
FINAL_STEPS = 5
ROWS = {"rigid": 6, "point": 3}


@dataclass
class HeldArm:
    """An arm, how it holds the object, and its nominal joints."""

    blocks: ArmBlocks
    kind: str  # "rigid" | "point"
    at: np.ndarray  # the grasp point (the tool frame's origin) in the object frame
    R_grasp: np.ndarray  # the tool frame's orientation in the object frame (rigid grasps)
    posture: list[int] = field(default_factory=list)  # joints that are coordinates of the cell
    q_nominal: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def rows(self) -> int:
        return ROWS[self.kind]

    @property
    def free(self) -> list[int]:
        return [j for j in range(self.blocks.n) if j not in self.posture]


def vee_skew(M: ca.SX) -> ca.SX:
    """1/2 vee(M - M^T)."""
    return 0.5 * ca.vertcat(M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1])


def quaternion_matrix(quat: ca.SX) -> ca.SX:
    """R of the quaternion (x, y, z, w), scaled to unit length (any non-zero quaternion)."""
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    k = 2 / (x * x + y * y + z * z + w * w)
    return ca.vertcat(
        ca.horzcat(1 - k * (y * y + z * z), k * (x * y - z * w), k * (x * z + y * w)),
        ca.horzcat(k * (x * y + z * w), 1 - k * (x * x + z * z), k * (y * z - x * w)),
        ca.horzcat(k * (x * z - y * w), k * (y * z + x * w), 1 - k * (x * x + y * y)),
    )


def grasp_error(arm: HeldArm, q: ca.SX, p_o: ca.SX, R_o: ca.SX) -> ca.SX:
    """Where the tool frame should be minus where it is: [p_t - p; 1/2 vee(R_t R^T - R R_t^T)]
    (position rows only for a point contact), world axes."""
    p, R, _ = arm.blocks.fk(q)
    e = p_o + R_o @ ca.DM(arm.at) - p
    if arm.kind == "point":
        return e
    Rt = R_o @ ca.DM(arm.R_grasp)
    return ca.vertcat(e, vee_skew(Rt @ R.T))


def newton_step(arm: HeldArm, q: ca.SX, p_o: ca.SX, R_o: ca.SX) -> ca.SX:
    _, _, J = arm.blocks.fk(q)
    Jf = J[: arm.rows, :][:, arm.free]
    dq = ca.solve(Jf, grasp_error(arm, q, p_o, R_o))
    parts = [q[j] for j in range(arm.blocks.n)]
    for k, j in enumerate(arm.free):
        parts[j] = q[j] + dq[k]
    return ca.vertcat(*parts)


def with_posture(arm: HeldArm, q: ca.SX, s: ca.SX) -> ca.SX:
    parts = [q[j] for j in range(arm.blocks.n)]
    for k, j in enumerate(arm.posture):
        parts[j] = s[k]
    return ca.vertcat(*parts)


def split_pose(x: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(p_o, R_o, s) of a configuration x."""
    return x[:3], quaternion_matrix(x[3:7]), x[7:]


def arm_joints(arms: list[HeldArm], x: ca.SX, x_nominal: np.ndarray) -> list[ca.SX]:
    """Each arm's joints at x (SX), by the path-following Newton program of the module docstring."""
    x_nom = ca.DM(x_nominal)
    quat = x[3:7]
    quat = ca.if_else(ca.dot(quat, x_nom[3:7]) >= 0, quat, -quat)  # the nominal's hemisphere
    target = ca.vertcat(x[:3], quat, x[7:])
    qs = [ca.DM(arm.q_nominal) for arm in arms]
    for k in range(1, STAGES + 1):
        t = k / STAGES
        p_o, R_o, s = split_pose(x_nom + t * (target - x_nom))
        steps = STEPS + (FINAL_STEPS if k == STAGES else 0)
        offset = 0
        for i, arm in enumerate(arms):
            q = with_posture(arm, qs[i], s[offset : offset + len(arm.posture)])
            offset += len(arm.posture)
            for _ in range(steps):
                q = newton_step(arm, q, p_o, R_o)
            qs[i] = q
    return qs


def closure_residual(arms: list[HeldArm], x: ca.SX, qs: list[ca.SX]) -> ca.SX:
    """Every arm's grasp error at its joints ``qs`` (6 or 3 rows per arm)."""
    p_o, R_o, _ = split_pose(x)
    return ca.vertcat(*[grasp_error(arm, q, p_o, R_o) for arm, q in zip(arms, qs)])


def solve_nominal(
    arm: HeldArm, p_o: np.ndarray, R_o: np.ndarray, seed: np.ndarray, tol: float = 1e-12
) -> np.ndarray:
    """Numbers: the arm's joints at the pose (p_o, R_o), its posture joints held at ``seed``, by
    damped Newton from ``seed``. Raises ValueError when it does not close (out of reach)."""
    q_sym = ca.SX.sym("q", arm.blocks.n)
    err = ca.Function("e", [q_sym], [grasp_error(arm, q_sym, ca.DM(p_o), ca.DM(R_o))])
    q = np.array(seed, dtype=float)
    free = arm.free
    for _ in range(200):
        e = np.array(err(q)).ravel()
        if np.max(np.abs(e)) < tol:
            return q
        J = arm.blocks.pose(q)[2][: arm.rows][:, free]
        damping = 1e-6 + min(1e-2, float(e @ e))
        step = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(arm.rows), e)
        q[free] += np.clip(step, -0.3, 0.3)
    raise ValueError(f"Newton did not close the grasp (error {np.max(np.abs(e)):.3g})")
