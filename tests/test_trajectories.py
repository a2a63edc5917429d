"""Task-space paths, the quintic time law and the joint reference, against hand geometry and finite
differences; rejection of paths that leave the workspace or pass a singularity."""

from __future__ import annotations

import numpy as np
import pytest

from coopgen import load_model
from coopgen.paper.scenario import PAPER_P1, PAPER_P2, paper_path
from coopgen.tasks import (
    LinePath,
    QuinticTimeLaw,
    SemicirclePath,
    TrajectoryError,
    WaypointPath,
    joint_reference,
)

P1, P2 = np.array(PAPER_P1), np.array(PAPER_P2)
# paper-arm geometry (paper-notes): shoulder at height d1 on the yaw axis, links l2, l3.
D1, L2, L3 = 0.5, 0.4, 0.3
SHOULDER = np.array([0.0, 0.0, D1])


@pytest.fixture(scope="module")
def arm():
    return load_model("paper-arm")


def test_quintic_law_rest_to_rest_and_its_derivatives():
    law = QuinticTimeLaw(2.0)
    s, ds, dds = law.evaluate([0.0, 1.0, 2.0, 2.5])
    assert s.tolist() == [0.0, 0.5, 1.0, 1.0]  # symmetric about T/2, held after T
    assert ds[[0, 2, 3]].tolist() == [0.0, 0.0, 0.0] and dds[[0, 2, 3]].tolist() == [0.0, 0.0, 0.0]
    assert ds[1] == pytest.approx(1.875 / 2.0)  # peak speed 15/8 / T
    t = np.linspace(0.01, 1.99, 200)
    h = 1e-6
    s_p, s_m = law.evaluate(t + h)[0], law.evaluate(t - h)[0]
    assert np.allclose((s_p - s_m) / (2 * h), law.evaluate(t)[1], atol=1e-8)
    d_p, d_m = law.evaluate(t + h)[1], law.evaluate(t - h)[1]
    assert np.allclose((d_p - d_m) / (2 * h), law.evaluate(t)[2], atol=1e-7)
    with pytest.raises(ValueError, match="T"):
        QuinticTimeLaw(0.0)


def _fd_check(path, s):
    p, dp, ddp = path.evaluate(s)
    h = 1e-6
    fp, fm = path.evaluate(s + h), path.evaluate(s - h)
    assert np.allclose((fp[0] - fm[0]) / (2 * h), dp, atol=1e-7)
    assert np.allclose((fp[1] - fm[1]) / (2 * h), ddp, atol=1e-6)


def test_line_and_semicircle_geometry():
    s = np.linspace(0.0, 1.0, 101)
    line = paper_path("line")
    p = line.evaluate(s)[0]
    assert np.allclose(p[0], P1) and np.allclose(p[-1], P2)
    assert np.allclose(np.cross(p - P1, P2 - P1), 0.0, atol=1e-15)  # on the segment
    _fd_check(line, s[1:-1])

    arc = paper_path("semicircle")
    p = arc.evaluate(s)[0]
    c, r = (P1 + P2) / 2, np.linalg.norm(P2 - P1) / 2
    assert np.allclose(p[0], P1) and np.allclose(p[-1], P2)
    assert np.allclose(np.linalg.norm(p - c, axis=1), r)
    assert np.allclose(p[:, 0], 0.40)  # the vertical plane x = 0.4
    # Bulging upward: above the chord, the midpoint at c + R e2, e2 the upward unit normal in the plane.
    assert np.all(p[1:-1, 2] > (P1 + s[1:-1, None] * (P2 - P1))[:, 2])
    chord = (P2 - P1) / np.linalg.norm(P2 - P1)
    e2 = np.array([0.0, -chord[2], chord[1]]) * np.sign(chord[1])
    assert np.allclose(p[50], c + r * e2)
    _fd_check(arc, s[1:-1])


def test_waypoint_spline_passes_through_points_smoothly():
    pts = np.array([P1, [0.45, 0.0, 0.5], [0.35, 0.15, 0.45], P2])
    path = WaypointPath(pts)
    u = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    u = u / u[-1]
    p, dp, ddp = path.evaluate(u)
    assert np.allclose(p, pts, atol=1e-15)
    assert np.allclose(ddp[[0, -1]], 0.0)  # natural ends
    for k in (1, 2):  # velocity and acceleration continuous across interior knots
        left, right = path.evaluate(np.array([u[k] - 1e-9])), path.evaluate(np.array([u[k] + 1e-9]))
        assert np.allclose(left[1], right[1], atol=1e-6) and np.allclose(left[2], right[2], atol=1e-5)
    _fd_check(path, np.linspace(0.01, 0.99, 97))
    two = WaypointPath([P1, P2]).evaluate(np.linspace(0, 1, 11))
    line = LinePath(P1, P2).evaluate(np.linspace(0, 1, 11))
    assert all(np.allclose(a, b, atol=1e-15) for a, b in zip(two, line))
    with pytest.raises(ValueError, match="waypoints"):
        WaypointPath([P1])
    with pytest.raises(ValueError, match="coincide"):
        WaypointPath([P1, P1, P2])
    with pytest.raises(ValueError, match="up"):
        SemicirclePath(P1, P1 + [0, 0, 0.2])


@pytest.mark.parametrize("name", ["line", "semicircle"])
def test_joint_reference_follows_the_task(arm, name):
    dt = 1e-3
    t = np.arange(3001) * dt
    ref = joint_reference(arm, paper_path(name), t)
    law = QuinticTimeLaw()
    s, ds, dds = law.evaluate(t)
    p, dp_ds, d2p = paper_path(name).evaluate(s)
    for k in range(0, len(t), 50):
        assert np.allclose(arm.tool_position(ref.q[k]), p[k], atol=1e-10)
        J = arm.tool_point_jacobian(ref.q[k])
        assert np.allclose(J @ ref.qd[k], dp_ds[k] * ds[k], atol=1e-10)
        acc = J @ ref.qdd[k] + arm.tool_point_jdot_qd(ref.q[k], ref.qd[k])
        assert np.allclose(acc, d2p[k] * ds[k] ** 2 + dp_ds[k] * dds[k], atol=1e-9)
    assert np.all(ref.q[:, 2] < 0)  # elbow up throughout
    assert np.allclose(ref.q[0], arm.ik(P1))
    # q_d' and q_d'' are the time derivatives of q_d (central differences, second order).
    inner = slice(1, -1)
    assert np.allclose((ref.q[2:] - ref.q[:-2]) / (2 * dt), ref.qd[inner], atol=5e-5)
    smooth = np.abs(t[inner] - law.T) > 2 * dt  # s''' jumps at T
    fd = (ref.qd[2:] - ref.qd[:-2]) / (2 * dt)
    assert np.allclose(fd[smooth], ref.qdd[inner][smooth], atol=5e-4)
    assert np.allclose(ref.qd[t >= law.T], 0.0) and np.allclose(ref.qdd[t > law.T], 0.0)


def test_path_out_of_reach_is_rejected_with_time_and_point(arm):
    t = np.arange(30001) * 1e-4
    far = np.array([1.5, 0.0, 0.5])
    with pytest.raises(TrajectoryError, match=r"leaves the workspace at t = \d\.\d{4} s, p = \(") as info:
        joint_reference(arm, LinePath(P1, far), t)
    err = info.value
    # The reported point is the first sample beyond the arm's reach l2 + l3 from the shoulder.
    reach = np.linalg.norm(err.point - SHOULDER)
    step = np.linalg.norm(far - P1) * 1.875 / 2.0 * 1e-4  # at most the path's peak speed times dt
    assert L2 + L3 < reach < L2 + L3 + step
    s = QuinticTimeLaw().evaluate([err.t])[0][0]
    assert np.allclose(err.point, P1 + s * (far - P1))
    assert f"t = {err.t:.4f} s" in str(err)
    with pytest.raises(TrajectoryError, match="starts out of the workspace at t = 0.0000 s"):
        joint_reference(arm, LinePath(far, P1), t)


def test_path_through_a_singularity_is_rejected_with_time_and_point(arm):
    # Through the yaw axis at (0, 0, 0.8): there l2 c2 + l3 c23 = 0 and det J = l2 l3 s3 (l2 c2 + l3 c23) = 0.
    a, b = np.array([0.2, -0.1, 0.8]), np.array([-0.2, 0.1, 0.8])
    t = np.arange(3001) * 1e-3
    with pytest.raises(TrajectoryError, match=r"passes a singularity at t = \d\.\d{4} s, p = \(") as info:
        joint_reference(arm, LinePath(a, b), t, singular_tol=1e-3)
    err = info.value
    assert err.t < 1.0  # before the axis, which the symmetric time law reaches at T/2
    radius = np.hypot(err.point[0], err.point[1])
    q = arm.ik(err.point)
    det_hand = L2 * L3 * np.sin(q[2]) * (L2 * np.cos(q[1]) + L3 * np.cos(q[1] + q[2]))
    assert abs(det_hand) < 1e-3 and radius < 0.03
    # One sample earlier the hand formula is still above the threshold: the first failing sample.
    s = QuinticTimeLaw().evaluate([err.t - 1e-3])[0][0]
    q = arm.ik(a + s * (b - a), q)
    assert abs(L2 * L3 * np.sin(q[2]) * (L2 * np.cos(q[1]) + L3 * np.cos(q[1] + q[2]))) >= 1e-3
    # Even a tiny threshold rejects it: on the axis itself (t = T/2, a grid point) det J is zero.
    with pytest.raises(TrajectoryError):
        joint_reference(arm, LinePath(a, b), t, singular_tol=1e-9)


def test_cli_rejects_a_path_before_running(capsys):
    from coopgen.cli import main

    code = main(
        ["simulate", "--system", "paper-arm", "--waypoints", "0.4,-0.3,0.3; 1.5,0,0.5", "--dt", "1e-3"]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "leaves the workspace at t = " in err and "p = (" in err


def test_a_c_backed_model_plans_the_same_reference(arm):
    """The C backend has no CasADi graphs; it plans on the same system's saved Functions."""
    times = np.linspace(0.0, 2.5, 51)
    ref = joint_reference(arm, paper_path("semicircle"), times)
    ref_c = joint_reference(load_model("paper-arm", backend="c"), paper_path("semicircle"), times)
    for a, b in ((ref.q, ref_c.q), (ref.qd, ref_c.qd), (ref.qdd, ref_c.qdd)):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)
    with pytest.raises(TrajectoryError):
        joint_reference(load_model("paper-arm", backend="c"), LinePath(P1, [2.0, 0.0, 0.3]), times)
