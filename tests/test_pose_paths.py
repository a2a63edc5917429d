"""Tasks for any arm: SO(3) maps against SciPy, joint waypoints, pose paths, the damped CLIK
planner (the tool follows the task, q_d' and q_d'' are the derivatives of q_d, the null-space
posture task resolves the redundancy, the damping is reported), and joint limits refused before
a run with the time and the joint."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from coopgen import load_model
from coopgen.report import quaternions
from coopgen.sim import simulate
from coopgen.tasks import (
    JointLimitError,
    JointPath,
    LinePath,
    PlannerOptions,
    PosePath,
    QuinticTimeLaw,
    TrajectoryError,
    joint_path_reference,
    plan_reference,
    so3,
)

UR5_START = np.array([0.3, -1.2, 1.5, -1.9, -1.57, 0.2])
PANDA_START = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


@pytest.fixture(scope="module")
def ur5():
    return load_model("ur5")


@pytest.fixture(scope="module")
def panda():
    return load_model("panda")


def test_so3_maps_agree_with_scipy():
    rng = np.random.default_rng(1)
    vectors = [rng.normal(size=3) * s for s in (1e-9, 1e-4, 0.3, 1.0, 2.5)] + [np.array([0, 0, np.pi - 1e-7])]
    for w in vectors:
        R = so3.exp(w)
        np.testing.assert_allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-14)
        np.testing.assert_allclose(so3.log(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-9)
        assert so3.angle_between(R, np.eye(3)) == pytest.approx(np.linalg.norm(w), abs=1e-12)
    # the error fed back is sin(theta) u: the log to second order
    small = np.array([2e-3, -1e-3, 3e-3])
    Rd, R = so3.exp(small) @ so3.exp(vectors[3]), so3.exp(vectors[3])
    np.testing.assert_allclose(so3.orientation_error(Rd, R), small, atol=1e-8)
    Rs = Rotation.random(50, random_state=3).as_matrix()
    q = quaternions(Rs)
    ref = Rotation.from_matrix(Rs).as_quat()[:, [3, 0, 1, 2]]
    np.testing.assert_allclose(q, ref * np.sign(ref[:, :1]), atol=1e-12)


def test_joint_waypoints_are_quintic_rest_to_rest(ur5):
    pts = np.array([UR5_START, UR5_START + 0.3, UR5_START - [0.2, 0, 0.1, 0, 0, 0.4]])
    path = JointPath(pts, times=[0.0, 1.0, 2.5])
    t = np.arange(30001) * 1e-4
    ref = joint_path_reference(ur5, path, t)
    for i, k in enumerate((0, 10000, 25000)):  # the waypoints, at rest
        np.testing.assert_allclose(ref.q[k], pts[i], atol=1e-15)
        assert np.allclose(ref.qd[k], 0) and np.allclose(ref.qdd[k], 0)
    # central differences: their own error, h^2/6 times the third derivative, is below 1e-7 here
    np.testing.assert_allclose((ref.q[2:] - ref.q[:-2]) / 2e-4, ref.qd[1:-1], atol=1e-7)
    smooth = np.min(np.abs(t[1:-1, None] - [1.0, 2.5]), axis=1) > 2e-4  # the jerk jumps at a waypoint
    fd = (ref.qd[2:] - ref.qd[:-2]) / 2e-4
    np.testing.assert_allclose(fd[smooth], ref.qdd[1:-1][smooth], atol=1e-6)
    k = 12000
    np.testing.assert_allclose(ref.p[k], ur5.tool_position(ref.q[k]), atol=1e-14)
    np.testing.assert_allclose(ref.dp[k], ur5.tool_point_jacobian(ref.q[k]) @ ref.qd[k], atol=1e-14)
    with pytest.raises(ValueError, match="times"):
        JointPath(pts, times=[0.0, 2.0, 1.0])


def _pose_path(model, q0, offset, turn):
    p0, R0 = model.tool_pose(q0)
    return PosePath(LinePath(p0, p0 + offset), rotation=R0 @ np.asarray(turn)), p0, R0


@pytest.mark.parametrize("arm", ["ur5", "panda"])
def test_pose_reference_follows_position_and_orientation(arm, ur5, panda):
    model, q0 = (ur5, UR5_START) if arm == "ur5" else (panda, PANDA_START)
    path, p0, R0 = _pose_path(model, q0, [0.08, -0.05, 0.06], [0.2, -0.1, 0.25])
    t = np.arange(0, 2.5 + 1e-12, 5e-4)
    ref = plan_reference(model, path, t, QuinticTimeLaw(2.0), q_start=q0)
    law = QuinticTimeLaw(2.0)
    s, ds, dds = law.evaluate(t)
    for k in range(0, len(t), 250):
        p, R = model.tool_pose(ref.q[k])
        np.testing.assert_allclose(p, p0 + s[k] * np.array([0.08, -0.05, 0.06]), atol=1e-9)
        assert so3.angle_between(so3.exp(s[k] * R0 @ [0.2, -0.1, 0.25]) @ R0, R) < 1e-9
        J = model.tool_jacobian(ref.q[k])
        np.testing.assert_allclose(J @ ref.qd[k], np.concatenate([ref.dp[k], ref.w[k]]), atol=1e-8)
        acc = J @ ref.qdd[k] + model.tool_jdot_qd(ref.q[k], ref.qd[k])
        np.testing.assert_allclose(acc, np.concatenate([ref.ddp[k], ref.dw[k]]), atol=1e-6)
    assert ref.miss.max() < 1e-9 and ref.miss_angle.max() < 1e-9 and not ref.damped.any()
    inner = slice(1, -1)
    np.testing.assert_allclose((ref.q[2:] - ref.q[:-2]) / 1e-3, ref.qd[inner], atol=1e-6)
    smooth = np.abs(t[inner] - 2.0) > 2e-3  # s''' jumps at T
    fd = (ref.qd[2:] - ref.qd[:-2]) / 1e-3
    np.testing.assert_allclose(fd[smooth], ref.qdd[inner][smooth], atol=1e-4)


def test_redundancy_is_resolved_by_the_posture_task(panda):
    """For the 7-DoF arm the part of q_d' in the null space of J is exactly the posture term
    N k_0 (q_posture - q_d) (numpy's pseudo-inverse, not the planner's solve)."""
    path, _, _ = _pose_path(panda, PANDA_START, [0.05, 0.05, -0.05], [0.0, 0.3, 0.0])
    posture = PANDA_START + np.array([0.2, 0.0, -0.2, 0.0, 0.1, 0.0, 0.0])
    opts = PlannerOptions(posture_gain=8.0)
    t = np.linspace(0, 2.0, 801)
    ref = plan_reference(panda, path, t, q_start=PANDA_START, posture=posture, options=opts)
    for k in range(0, len(t), 100):
        J = panda.tool_jacobian(ref.q[k])
        N = np.eye(7) - np.linalg.pinv(J) @ J
        np.testing.assert_allclose(N @ ref.qd[k], N @ (8.0 * (posture - ref.q[k])), atol=1e-9)
    # without the posture task the self-motion does not drift towards the posture
    free = plan_reference(
        panda, path, t, q_start=PANDA_START, posture=posture, options=PlannerOptions(posture_gain=0)
    )
    assert np.linalg.norm(ref.q[-1] - posture) < np.linalg.norm(free.q[-1] - posture)


def test_position_paths_for_arms_of_any_size(ur5):
    planar = load_model("planar-2link")
    q0 = np.array([0.4, 0.8])
    p0 = planar.tool_position(q0)
    t = np.linspace(0, 2.0, 401)
    J = planar.tool_point_jacobian(q0)
    in_plane = J @ np.array([0.1, -0.2])  # a direction the arm can move in
    ref = plan_reference(planar, LinePath(p0, p0 + in_plane), t, q_start=q0)
    np.testing.assert_allclose(planar.tool_position(ref.q[-1]), p0 + in_plane, atol=1e-9)
    normal = np.cross(J[:, 0], J[:, 1])
    with pytest.raises(TrajectoryError, match="cannot follow it at t = "):
        plan_reference(planar, LinePath(p0, p0 + 0.05 * normal / np.linalg.norm(normal)), t, q_start=q0)
    # a 6-DoF arm on a position path: the orientation is free, the posture task holds the rest
    p0 = ur5.tool_position(UR5_START)
    ref = plan_reference(ur5, LinePath(p0, p0 + [0.1, 0.0, -0.05]), t, q_start=UR5_START)
    np.testing.assert_allclose(ur5.tool_position(ref.q[-1]), p0 + [0.1, 0.0, -0.05], atol=1e-9)
    assert ref.R is None


def test_damping_near_a_singularity_is_reported_or_refused(ur5):
    """UR5's wrist is singular at wrist_2 = 0 (joints 4 and 6 align): starting next to it, the
    inverse is damped; the plan is refused where the damping takes the tool off the path, and
    reported (with the time and the manipulability) where it stays within the tolerance."""
    q0 = UR5_START.copy()
    q0[4] = 0.01
    J = ur5.tool_jacobian(q0)
    mu0 = np.linalg.det(J @ J.T)
    path, _, _ = _pose_path(ur5, q0, [0.0, 0.0, 0.0], [0.3, 0.0, 0.0])
    t = np.linspace(0, 2.0, 401)
    opts = PlannerOptions(mu_min=20 * mu0, damping=0.05)
    with pytest.raises(TrajectoryError, match=r"damped near a singularity \(det\(J J\^T\) = "):
        plan_reference(ur5, path, t, q_start=q0, options=opts)
    loose = PlannerOptions(mu_min=20 * mu0, damping=0.05, tolerance=0.5)
    ref = plan_reference(ur5, path, t, q_start=q0, options=loose)
    assert ref.damped[0] and ref.notes and "damped near a singularity for t in [0.0000" in ref.notes[0]
    assert ref.miss_angle.max() > 1e-4  # the damped reference leaves the path: the price, reported


def test_joint_limits_are_refused_before_the_run_with_time_and_joint(panda, ur5):
    # Panda's joint 4 must stay below -0.0698 rad; this path takes it to 0 at t = 3 s.
    target = PANDA_START.copy()
    target[3] = 0.0
    dt = 1e-3
    path = JointPath(np.array([PANDA_START, target]), segment=3.0)
    with pytest.raises(JointLimitError, match=r"joint 'panda_joint4' \(joint 4\) leaves its range") as err:
        simulate(panda, path, _ct(panda), duration=3.5, dt=dt)
    s = (-0.0698 - PANDA_START[3]) / (0.0 - PANDA_START[3])
    crossing = brentq(lambda x: QuinticTimeLaw(3.0).evaluate([x])[0][0] - s, 0.0, 3.0)
    assert err.value.joint == "panda_joint4" and crossing < err.value.t <= crossing + dt / 2 + 1e-12
    assert f"t = {err.value.t:.4f} s" in str(err.value)
    fast = JointPath(np.array([UR5_START, UR5_START + [3.0, 0, 0, 0, 0, 0]]), segment=0.5)
    with pytest.raises(
        JointLimitError, match=r"'shoulder_pan_joint' \(joint 1\) moves at .* beyond its velocity"
    ):
        simulate(ur5, fast, _ct(ur5), duration=1.0, dt=1e-3)


def _ct(model):
    from coopgen import ComputedTorqueController

    return ComputedTorqueController(lam=[10.0] * model.n, kd=[1.0] * model.n, pi0="nominal")
