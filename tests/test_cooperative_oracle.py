"""The reduced cooperative models against simulations of the whole closed chain.

Oracle 1 (written here, numpy + Pinocchio for each arm's own H and bias forces): every arm's
joints plus the object's pose are coordinates, the object obeys Newton-Euler, and each grasp is a
constraint solved with Lagrange multipliers (the KKT system of the constrained dynamics). Oracle 2
("facing"): Pinocchio's own constrained dynamics, pin.constraintDynamics with a CONTACT_6D (the
rigid grasp) and a CONTACT_3D (the point contact) RigidConstraintModel.

The arms are rebuilt from the description files alone (TOML read here, expressions by the
description grammar), and consistent states are made here by inverse kinematics of this file's own,
not by the derivation: what is compared is the joint acceleration of the first arm, from the oracle
and from ``Model.forward_dynamics``, under the per-arm torques that ``Model.distribute`` gives for a
random reduced torque (with a random squeeze, which must change nothing).
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from coopgen_derive.describe.expressions import parse_expression

import coopgen
from coopgen.cooperative import constraint_maps

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "derivation" / "models"
STATES = 500
TOL = 1e-9


# --- the arms, from their description files ------------------------------------------------------
def _value(x, quantities: dict) -> float:
    """A number, or an expression of the file's quantities read by the description grammar (text is
    parsed, never run as code)."""
    if not isinstance(x, str):
        return float(x)
    values = {sp.Symbol(k, real=True): v for k, v in quantities.items()}
    return float(parse_expression(x, values).subs(values))


def _inertia(table: dict, quantities: dict) -> np.ndarray:
    g = {k: _value(table.get(k, 0), quantities) for k in ("xx", "yy", "zz", "xy", "xz", "yz")}
    return np.array([[g["xx"], g["xy"], g["xz"]], [g["xy"], g["yy"], g["yz"]], [g["xz"], g["yz"], g["zz"]]])


def _add_arm(model: pin.Model, arm_file: Path, base: pin.SE3, prefix: str) -> tuple[list[int], int]:
    data = tomllib.loads(arm_file.read_text())
    qs = data.get("quantities", {})
    parent = 0
    joints = []
    for i, link in enumerate(data["links"]):
        j = link["joint"]
        placement = pin.SE3(
            pin.rpy.rpyToMatrix(*[float(v) for v in j.get("rpy", [0, 0, 0])]),
            np.array([_value(v, qs) for v in j["origin"]]),
        )
        if i == 0:
            placement = base * placement
        jid = model.addJoint(
            parent,
            pin.JointModelRevoluteUnaligned(np.array(j["axis"], dtype=float)),
            placement,
            f"{prefix}{link['name']}",
        )
        inertia = _inertia(link["inertia"], qs)
        model.appendBodyToJoint(
            jid,
            pin.Inertia(_value(link["mass"], qs), np.array([_value(c, qs) for c in link["com"]]), inertia),
            pin.SE3.Identity(),
        )
        joints.append(jid)
        parent = jid
    names = [link["name"] for link in data["links"]]
    tool_joint = joints[names.index(data["tool"]["link"])]
    point = np.array([_value(v, qs) for v in data["tool"]["point"]])
    fid = model.addFrame(
        pin.Frame(f"{prefix}tool", tool_joint, pin.SE3(np.eye(3), point), pin.FrameType.OP_FRAME)
    )
    return joints, fid


class Chain:
    """Both arms of a cooperative file in one Pinocchio model (optionally with the object as a
    free-flyer), and the object's data, all read from the TOML files."""

    def __init__(self, name: str, with_object: bool = False):
        spec = tomllib.loads((MODELS / f"{name}.toml").read_text())
        qs = spec.get("quantities", {})
        self.model = pin.Model()
        self.model.gravity.linear = np.array([0.0, 0.0, -float(spec["gravity"])])
        self.arm_joints, self.tools = [], []
        for arm in spec["arms"]:
            b = arm["base"]
            base = pin.SE3(
                pin.rpy.rpyToMatrix(*[_value(v, {}) for v in b.get("rpy", [0, 0, 0])]),
                np.array([_value(v, qs) for v in b["origin"]]),
            )
            joints, fid = _add_arm(self.model, MODELS / arm["description"], base, f"{arm['name']}_")
            self.arm_joints.append(joints)
            self.tools.append(fid)
        obj = spec["object"]
        self.mass = _value(obj["mass"], qs)
        self.com = np.array([_value(c, qs) for c in obj["com"]])
        self.inertia = _inertia(obj["inertia"], qs)
        nom = obj["nominal"]
        self.R_nom = pin.rpy.rpyToMatrix(*[_value(v, {}) for v in nom.get("rpy", [0, 0, 0])])
        self.p_nom = np.array([_value(v, qs) for v in nom["origin"]])
        self.grasps = spec["grasps"]
        self.at = [np.array([_value(v, qs) for v in gr["at"]]) for gr in self.grasps]
        self.n_arm_dofs = self.model.nv
        if with_object:
            self.object_joint = self.model.addJoint(
                0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object"
            )
            self.model.appendBodyToJoint(
                self.object_joint, pin.Inertia(self.mass, self.com, self.inertia), pin.SE3.Identity()
            )
        self.data = self.model.createData()

    def kinematics(self, q: np.ndarray, v: np.ndarray) -> None:
        nv = self.model.nv
        pin.forwardKinematics(self.model, self.data, q, v, np.zeros(nv))
        pin.updateFramePlacements(self.model, self.data)
        pin.computeJointJacobians(self.model, self.data, q)

    def tool(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tool point (world), rotation of its link, 6 x nv Jacobian and J' q' (world axes)."""
        fid = self.tools[i]
        M = self.data.oMf[fid]
        J = pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
        a = pin.getFrameClassicalAcceleration(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
        return M.translation.copy(), M.rotation.copy(), J, np.concatenate([a.linear, a.angular])

    def arm_slice(self, i: int) -> slice:
        j = self.arm_joints[i]
        return slice(self.model.joints[j[0]].idx_v, self.model.joints[j[-1]].idx_v + 1)


def _newton_ik(chain: Chain, i: int, q: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Arm i's joints (the others held) with its tool point on ``target``."""
    q = q.copy()
    s = chain.arm_slice(i)
    for _ in range(60):
        chain.kinematics(q, np.zeros(chain.model.nv))
        p, _, J, _ = chain.tool(i)
        r = p - target
        if np.max(np.abs(r)) < 1e-14:
            break
        q[s] -= np.linalg.solve(J[:3, s], r)
    chain.kinematics(q, np.zeros(chain.model.nv))
    if not np.max(np.abs(chain.tool(i)[0] - target)) < 1e-12:
        raise ValueError(f"arm {i} cannot reach {target}")
    return q


# --- consistent states -----------------------------------------------------------------------------
class Layout:
    """Nominal pose and consistent states of a two-arm file, by this file's own kinematics."""

    def __init__(self, chain: Chain, model: coopgen.Model):
        self.chain = chain
        self.model = model
        self.rigid = chain.grasps[0]["type"] == "rigid"
        q = np.zeros(chain.n_arm_dofs)
        for i in range(2):
            s = chain.arm_slice(i)
            target = chain.p_nom + chain.R_nom @ chain.at[i]
            base = chain.model.jointPlacements[chain.arm_joints[i][0]]
            local = base.actInv(target)
            q[s] = [np.arctan2(local[1], local[0]), 1.0, -1.5]  # an elbow-up seed
            q = _newton_ik(chain, i, q, target)
            assert q[s][2] < 0, "the nominal pose must be elbow-up"
        self.q_nom = q
        chain.kinematics(q, np.zeros(chain.n_arm_dofs))
        _, R3, _, _ = chain.tool(0)
        self.R_rel = R3.T @ chain.R_nom

    def state(self, rng: np.random.Generator, spread: float) -> dict:
        """A random consistent state (resampled while the second arm cannot follow)."""
        for _ in range(20):
            try:
                return self._state(rng, spread)
            except ValueError:
                continue
        raise AssertionError("no consistent state found in 20 draws")

    def _state(self, rng: np.random.Generator, spread: float) -> dict:
        ch = self.chain
        nv = ch.n_arm_dofs
        s0, s1 = ch.arm_slice(0), ch.arm_slice(1)
        target = self.q_nom[s0] + rng.uniform(-spread, spread, 3)
        q = self.q_nom.copy()
        # Follow the chain from the nominal pose: the second arm's joints by continuation.
        for t in np.linspace(0, 1, 9)[1:]:
            q[s0] = self.q_nom[s0] + t * (target - self.q_nom[s0])
            ch.kinematics(q, np.zeros(nv))
            tip0, R3, J0, _ = ch.tool(0)
            R_o = R3 @ self.R_rel if self.rigid else ch.R_nom
            p_o = tip0 - R_o @ ch.at[0]
            q = _newton_ik(ch, 1, q, p_o + R_o @ ch.at[1])
        qd = np.zeros(nv)
        qd[s0] = rng.uniform(-2, 2, 3)
        ch.kinematics(q, qd)
        _, _, J0, _ = ch.tool(0)
        w = J0[3:, s0] @ qd[s0] if self.rigid else np.zeros(3)
        v_o = J0[:3, s0] @ qd[s0] - np.cross(w, R_o @ ch.at[0])  # the object's origin, world
        _, _, J1, _ = ch.tool(1)
        qd[s1] = np.linalg.solve(J1[:3, s1], v_o + np.cross(w, R_o @ ch.at[1]))
        ch.kinematics(q, qd)
        return {"q": q, "qd": qd, "R_o": R_o, "p_o": p_o, "v_o": v_o, "w": w}


# --- oracle 1: Lagrange multipliers -----------------------------------------------------------------
def oracle_accelerations(layout: Layout, st: dict, P: list[np.ndarray]) -> np.ndarray:
    """All coordinates' accelerations: arms (6), then the object's (translation, and for a free
    object the body-frame angular acceleration)."""
    ch = layout.chain
    q, qd = st["q"], st["qd"]
    nv = ch.n_arm_dofs
    M_arms = pin.crba(ch.model, ch.data, q)
    M_arms = np.triu(M_arms) + np.triu(M_arms, 1).T
    h_arms = pin.nonLinearEffects(ch.model, ch.data, q, qd)
    ch.kinematics(q, qd)
    R, w_world = st["R_o"], st["w"]
    m, Ic = ch.mass, ch.inertia
    g = -ch.model.gravity.linear
    free = layout.rigid
    no = 6 if free else 3
    # Object coordinates: world acceleration of its origin (= CoM here: com is 0), and for a free
    # object the body angular acceleration; Newton-Euler about the CoM.
    assert np.allclose(ch.com, 0)
    w_b = R.T @ w_world
    M_o = np.zeros((no, no))
    M_o[:3, :3] = m * np.eye(3)
    h_o = np.zeros(no)
    h_o[:3] = m * g
    if free:
        M_o[3:, 3:] = Ic
        h_o[3:] = np.cross(w_b, Ic @ w_b)
    M = np.zeros((nv + no, nv + no))
    M[:nv, :nv] = M_arms
    M[nv:, nv:] = M_o
    h = np.concatenate([h_arms, h_o])
    tau = np.concatenate([P[0], P[1], np.zeros(no)])
    rows, rhs = [], []
    for i in range(2):
        _, _, J, drift = ch.tool(i)
        a_w = R @ ch.at[i]
        # tool point = p_o + R a: J q'' + J' q' = p_o'' + w' x (R a) + w x (w x R a)
        A = np.zeros((3, nv + no))
        A[:, :nv] = J[:3]
        A[:, nv : nv + 3] = -np.eye(3)
        if free:
            A[:, nv + 3 :] = pin.skew(a_w) @ R  # -(R w_b') x a_w = a_w x (R w_b')
        rows.append(A)
        rhs.append(-drift[:3] + np.cross(w_world, np.cross(w_world, a_w)))
        if free and ch.grasps[i]["type"] == "rigid":
            # the link's angular velocity is the object's: J_w q'' + J_w' q' = R w_b'
            A = np.zeros((3, nv + no))
            A[:, :nv] = J[3:]
            A[:, nv + 3 :] = -R
            rows.append(A)
            rhs.append(-drift[3:])
    A = np.vstack(rows)
    b = np.concatenate(rhs)
    k = A.shape[0]
    K = np.block([[M, -A.T], [A, np.zeros((k, k))]])
    sol = np.linalg.solve(K, np.concatenate([tau - h, b]))
    return sol[: nv + no]


@pytest.fixture(scope="module", params=["paper", "facing"])
def system(request):
    model = coopgen.load_model(request.param)
    chain = Chain(request.param)
    return request.param, model, Layout(chain, model)


def test_nominal_pose_and_follower_joints_agree(system) -> None:
    name, model, layout = system
    arms = [dataclasses.asdict(a) for a in model.info.cooperative.arms]
    ch = layout.chain
    for i in range(2):
        assert np.allclose(arms[i]["q_nominal"], layout.q_nom[ch.arm_slice(i)], atol=1e-10)
    rng = np.random.default_rng(11)
    for _ in range(50):
        st = layout.state(rng, 1.0 if name == "paper" else 0.2)
        q1 = st["q"][ch.arm_slice(0)]
        configs = model.arm_configurations(q1)
        assert np.allclose(configs[1], st["q"][ch.arm_slice(1)], atol=1e-10)
        W = np.vstack(constraint_maps(model, q1))
        assert np.allclose(W[3:] @ st["qd"][ch.arm_slice(0)], st["qd"][ch.arm_slice(1)], atol=1e-10)


def test_forward_dynamics_matches_the_full_coordinate_oracle(system) -> None:
    name, model, layout = system
    ch = layout.chain
    rng = np.random.default_rng(5)
    spread = 1.0 if name == "paper" else 0.2
    worst = 0.0
    for _ in range(STATES):
        st = layout.state(rng, spread)
        q1, qd1 = st["q"][ch.arm_slice(0)], st["qd"][ch.arm_slice(0)]
        tau = rng.normal(0, 5, 3)
        P = model.distribute(q1, qd1, tau, squeeze=rng.uniform(0, 20))
        acc = oracle_accelerations(layout, st, P)
        qdd = model.forward_dynamics(q1, qd1, tau)
        scale = max(1.0, np.max(np.abs(acc[:3])))
        worst = max(worst, np.max(np.abs(qdd - acc[ch.arm_slice(0)])) / scale)
    print(f"{name}: worst |qdd - oracle| (relative to max(1, |qdd|)) = {worst:.2e}")
    assert worst < TOL


def test_distribute_shares_equally_when_the_arms_move_alike() -> None:
    model = coopgen.load_model("paper")
    rng = np.random.default_rng(2)
    for _ in range(20):
        q, qd, tau = rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3), rng.normal(0, 5, 3)
        Pa, Pb = model.distribute(q, qd, tau)
        assert np.allclose(Pa, tau / 2, atol=1e-14) and np.allclose(Pb, tau / 2, atol=1e-14)


def test_distribute_is_the_minimum_norm_split_and_squeeze_adds_no_reduced_torque() -> None:
    for name in ("paper", "facing"):
        model = coopgen.load_model(name)
        q0 = np.array(model.info.cooperative.arms[0].q_nominal)
        rng = np.random.default_rng(4)
        for _ in range(20):
            q = q0 + rng.uniform(-0.3, 0.3, 3)
            tau = rng.normal(0, 5, 3)
            W = np.vstack(constraint_maps(model, q))
            P = np.concatenate(model.distribute(q, np.zeros(3), tau))
            assert np.allclose(W.T @ P, tau, atol=1e-12)
            # any other split with the same reduced torque differs by a null-space vector of W^T
            null = np.linalg.svd(W.T)[2][3:].T
            other = P + null @ rng.normal(size=null.shape[1])
            assert np.allclose(W.T @ other, tau, atol=1e-12)
            assert np.linalg.norm(P) <= np.linalg.norm(other) + 1e-12
            squeezed = np.concatenate(model.distribute(q, np.zeros(3), tau, squeeze=15.0))
            assert np.allclose(W.T @ squeezed, tau, atol=1e-12)
            assert np.linalg.norm(squeezed - P) > 1e-3  # the squeeze is there, internal only


# --- oracle 2: Pinocchio's constrained dynamics ("facing") ------------------------------------------
def test_facing_matches_pinocchio_constraint_dynamics() -> None:
    model = coopgen.load_model("facing")
    chain = Chain("facing", with_object=True)
    arms_only = Chain("facing")
    layout = Layout(arms_only, model)
    pm = chain.model
    R3_nom_tool = pin.SE3(layout.R_rel, pm.frames[chain.tools[0]].placement.translation)
    c6 = pin.RigidConstraintModel(
        pin.ContactType.CONTACT_6D,
        pm,
        chain.arm_joints[0][-1],
        R3_nom_tool,
        chain.object_joint,
        pin.SE3(np.eye(3), chain.at[0]),
        pin.LOCAL,
    )
    c3 = pin.RigidConstraintModel(
        pin.ContactType.CONTACT_3D,
        pm,
        chain.arm_joints[1][-1],
        pm.frames[chain.tools[1]].placement,
        chain.object_joint,
        pin.SE3(np.eye(3), chain.at[1]),
        pin.LOCAL,
    )
    models = pin.StdVec_RigidConstraintModel()
    models.extend([c6, c3])
    datas = pin.StdVec_RigidConstraintData()
    datas.extend([c.createData() for c in models])
    data = pm.createData()
    pin.initConstraintDynamics(pm, data, models, datas)
    settings = pin.ProximalSettings(1e-14, 0.0, 1)
    rng = np.random.default_rng(9)
    worst = 0.0
    s0 = arms_only.arm_slice(0)
    for _ in range(STATES):
        st = layout.state(rng, 0.2)
        q1, qd1 = st["q"][s0], st["qd"][s0]
        quat = pin.Quaternion(st["R_o"]).coeffs()  # x, y, z, w
        q = np.concatenate([st["q"], st["p_o"], quat])
        v = np.concatenate([st["qd"], st["R_o"].T @ st["v_o"], st["R_o"].T @ st["w"]])
        tau_r = rng.normal(0, 5, 3)
        P = model.distribute(q1, qd1, tau_r, squeeze=rng.uniform(0, 20))
        tau = np.concatenate([P[0], P[1], np.zeros(6)])
        a = pin.constraintDynamics(pm, data, q, v, tau, models, datas, settings)
        qdd = model.forward_dynamics(q1, qd1, tau_r)
        worst = max(worst, np.max(np.abs(qdd - a[s0])) / max(1.0, np.max(np.abs(a[s0]))))
    print(f"facing: worst |qdd - pin.constraintDynamics| = {worst:.2e}")
    assert worst < TOL
