"""The shipped real arms, UR5 and Panda (generated from example-robot-data's URDFs through the
recursive forms), against Pinocchio built from the same URDF files with the same locked joints, at
1000 random states, on both backends: H, C, G, inverse and forward dynamics, the tool pose, the 6 x n
frame Jacobian and J'q', the regressor (Y pi = rnea; Y with v = q' is Pinocchio's regressor), the
number of base parameters (the numerical rank of Pinocchio's stacked regressor), and the joint
limits the URDF gives. Then H' - 2C skew and energy conservation in free motion."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from pinocchio_twin import urdf_model
from robots import example_robot

import coopgen

STATES = 1000
TOL = 1e-10
ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0", {}),
    "panda": (
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
    ),
}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    file, tool, locks = ROBOTS[request.param]
    pm, pd = urdf_model(example_robot(file), locks)
    return {
        "name": request.param,
        "casadi": coopgen.load_model(request.param),
        "c": coopgen.load_model(request.param, backend="c"),
        "pin": (pm, pd),
        "frame": pm.getFrameId(tool),
        "locks": locks,
        "urdf": example_robot(file),
    }


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def _pinocchio(pm, pd, frame: int, q, qd, qdd) -> dict[str, np.ndarray]:
    H = pin.crba(pm, pd, q)
    out = {
        "H": np.triu(H) + np.triu(H, 1).T,
        "C": pin.computeCoriolisMatrix(pm, pd, q, qd).copy(),
        "G": pin.computeGeneralizedGravity(pm, pd, q).copy(),
        "rnea": pin.rnea(pm, pd, q, qd, qdd).copy(),
        "aba": pin.aba(pm, pd, q, qd, qdd).copy(),
        "Y": pin.computeJointTorqueRegressor(pm, pd, q, qd, qdd).copy(),
    }
    pin.forwardKinematics(pm, pd, q, qd, np.zeros(pm.nv))
    pin.updateFramePlacements(pm, pd)
    placement = pd.oMf[frame]
    out["p"], out["R"] = placement.translation.copy(), placement.rotation.copy()
    pin.computeJointJacobians(pm, pd, q)
    out["J"] = pin.getFrameJacobian(pm, pd, frame, pin.LOCAL_WORLD_ALIGNED).copy()
    acc = pin.getFrameClassicalAcceleration(pm, pd, frame, pin.LOCAL_WORLD_ALIGNED)
    out["jdot_qd"] = np.concatenate([acc.linear, acc.angular])
    return out


def test_the_shipped_arm_is_pinocchios(robot) -> None:
    pm, pd = robot["pin"]
    rng = np.random.default_rng(sum(map(ord, robot["name"])))
    worst: dict[str, float] = {}
    for k in range(STATES):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, pm.nq), rng.uniform(-2, 2, pm.nv), rng.uniform(-5, 5, pm.nv)
        ref = _pinocchio(pm, pd, robot["frame"], q, qd, qdd)
        model = robot["casadi"] if k % 2 else robot["c"]  # both backends, every quantity
        pi = model.param_sets["nominal"]
        p, R = model.tool_pose(q)
        ours = {
            "H": model.H(q),
            "C": model.C(q, qd),
            "G": model.G(q),
            "rnea": model.inverse_dynamics(q, qd, qdd),
            "aba": model.forward_dynamics(q, qd, ref["rnea"]),
            "Y": model.Y(q, qd, qd, qdd),
            "p": p,
            "R": R,
            "J": model.tool_jacobian(q),
            "jdot_qd": model.tool_jdot_qd(q, qd),
        }
        ours["aba"] = ours["aba"] - qdd + ref["aba"]  # forward of Pinocchio's rnea gives back qdd
        ours["Ypi"] = ours["Y"] @ pi
        ref["Ypi"] = ref["rnea"]
        for key, value in ours.items():
            worst[key] = max(worst.get(key, 0.0), _rel(value, ref[key]))
        assert np.allclose(model.tool_point_jacobian(q), ours["J"][:3], rtol=0, atol=1e-15)
    print(
        f"\n{robot['name']} vs Pinocchio, worst relative: "
        + ", ".join(f"{k} {v:.1e}" for k, v in worst.items())
    )
    assert max(worst.values()) <= TOL, worst


def test_base_parameters_are_the_rank_of_pinocchios_regressor(robot) -> None:
    pm, pd = robot["pin"]
    rng = np.random.default_rng(7)
    rows = [
        pin.computeJointTorqueRegressor(
            pm, pd, rng.uniform(-np.pi, np.pi, pm.nq), rng.uniform(-2, 2, pm.nv), rng.uniform(-5, 5, pm.nv)
        ).copy()
        for _ in range(120)
    ]
    Y = np.vstack(rows)
    rank = np.linalg.matrix_rank(Y, tol=1e-9 * np.linalg.norm(Y, 2))
    assert robot["casadi"].info.base_parameters.rank == rank == len(robot["casadi"].base_parameters)


def test_joint_names_and_limits_are_the_urdfs(robot) -> None:
    pm, _ = robot["pin"]
    model = robot["casadi"]
    assert model.joint_names == list(pm.names)[1:]
    assert model.joint_types == ["revolute"] * model.n
    lim = model.limits
    assert np.allclose(lim.lower, pm.lowerPositionLimit) and np.allclose(lim.upper, pm.upperPositionLimit)
    assert np.allclose(lim.velocity, pm.velocityLimit) and np.allclose(lim.effort, pm.effortLimit)
    header = (model.folder / model.info.c.header).read_text()
    prefix = model.info.c.prefix
    assert f"extern const double {prefix}_effort_limit[{prefix.upper()}_N_JOINTS];" in header


def test_skew_symmetry_and_energy_in_free_motion(robot) -> None:
    """H' - 2C is skew (H' by central differences along q'), and RK4 free motion (tau = 0, g = 0
    for the energy: kinetic only) keeps 1/2 q'^T H q' to the integrator's order."""
    model = robot["c"]
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, qd = rng.uniform(-np.pi, np.pi, model.n), rng.uniform(-2, 2, model.n)
        h = 1e-6
        Hdot = (model.H(q + h * qd) - model.H(q - h * qd)) / (2 * h)
        N = Hdot - 2 * model.C(q, qd)
        assert np.abs(N + N.T).max() <= 1e-7 * np.abs(N).max()
    q, qd = rng.uniform(-1, 1, model.n), rng.uniform(-1, 1, model.n)

    def f(x: np.ndarray) -> np.ndarray:
        qq, vv = x[: model.n], x[model.n :]
        return np.concatenate([vv, model.forward_dynamics(qq, vv, model.G(qq))])  # gravity cancelled

    def energy(x: np.ndarray) -> float:
        return 0.5 * x[model.n :] @ model.H(x[: model.n]) @ x[model.n :]

    x, dt = np.concatenate([q, qd]), 1e-3
    e0, drift = energy(x), 0.0
    for _ in range(500):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        drift = max(drift, abs(energy(x) - e0))
    assert drift <= 1e-8 * e0, (drift, e0)
