"""MuJoCo's own URDF compiler as an independent plant: the same mechanism as Pinocchio's model of
the same URDF (mass matrix, bias, gravity, forward dynamics at random states), the import settings
that make it so, RK4 stepping with a held torque, and the stepping helper's bookkeeping."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

from coopgen.plants import (  # noqa: E402
    MujocoPlant,
    mjcf_from_urdf,
    moving_joint_names,
    mujoco_model_from_urdf,
    save_model,
)
from coopgen.plants.mujoco_urdf import import_mujoco  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
STATES = 200
# Finger joints locked at two different openings: a lock that ignored its value (or swapped the
# fingers) would move the fingers' centres of mass and change the hand's inertia.
PANDA_LOCKS = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.035}


def robots_folder() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


ARMS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", {}),
    "panda": ("panda_description/urdf/panda.urdf", PANDA_LOCKS),
    # hinges locked too, one of them in the middle of the chain
    "ur5-locked": ("ur_description/urdf/ur5_robot.urdf", {"elbow_joint": -1.1, "wrist_3_joint": 0.7}),
}


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request: pytest.FixtureRequest) -> tuple[Path, dict[str, float]]:
    relative, locks = ARMS[request.param]
    return robots_folder() / relative, locks


def pinocchio_of(urdf: Path, locks: dict[str, float]) -> tuple[object, object]:
    """Pinocchio's model of the URDF, reduced by buildReducedModel with the same locks."""
    model = pin.buildModelFromUrdf(str(urdf))
    if locks:
        q_lock = pin.neutral(model)
        for name, value in locks.items():
            q_lock[model.joints[model.getJointId(name)].idx_q] = value
        model = pin.buildReducedModel(model, [model.getJointId(n) for n in locks], q_lock)
    return model, model.createData()


def mujoco_terms(m, d, q, qd, tau):
    """(M, bias, gravity, qacc) of MuJoCo at one state, tau applied through qfrc_applied."""
    d.qpos[:], d.qvel[:], d.qfrc_applied[:], d.ctrl[:] = q, qd, tau, 0
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    bias, qacc = d.qfrc_bias.copy(), d.qacc.copy()
    d.qvel[:] = 0
    mujoco.mj_forward(m, d)
    return M, bias, d.qfrc_bias.copy(), qacc


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_same_mechanism_as_pinocchio(arm):
    urdf, locks = arm
    m = mujoco_model_from_urdf(urdf, locks)
    d = mujoco.MjData(m)
    pm, pd = pinocchio_of(urdf, locks)
    assert moving_joint_names(m) == list(pm.names)[1:]  # same joints, same order
    rng = np.random.default_rng(7)
    worst = dict.fromkeys(("M", "bias", "gravity", "qacc"), 0.0)
    for _ in range(STATES):
        q, qd = rng.uniform(-np.pi, np.pi, m.nq), rng.uniform(-3, 3, m.nv)
        tau = rng.uniform(-30, 30, m.nv)
        M, bias, gravity, qacc = mujoco_terms(m, d, q, qd, tau)
        H = pin.crba(pm, pd, q)
        H = np.triu(H) + np.triu(H, 1).T
        worst["M"] = max(worst["M"], relative(M, H))
        worst["bias"] = max(worst["bias"], relative(bias, pin.rnea(pm, pd, q, qd, np.zeros(m.nv))))
        worst["gravity"] = max(worst["gravity"], relative(gravity, pin.computeGeneralizedGravity(pm, pd, q)))
        worst["qacc"] = max(worst["qacc"], relative(qacc, pin.aba(pm, pd, q, qd, tau)))
    print(f"{urdf.name}: worst relative differences over {STATES} states: {worst}")
    assert max(worst.values()) < 1e-12, worst


def test_finger_locks_act_at_their_values():
    urdf = robots_folder() / ARMS["panda"][0]
    opened = mujoco_model_from_urdf(urdf, PANDA_LOCKS)
    closed = mujoco_model_from_urdf(urdf, dict.fromkeys(PANDA_LOCKS, 0.0))
    q = np.random.default_rng(1).uniform(-2, 2, opened.nq)
    M_open, M_closed = (
        mujoco_terms(m, mujoco.MjData(m), q, np.zeros(7), np.zeros(7))[0] for m in (opened, closed)
    )
    assert relative(M_open, M_closed) > 1e-6
    # the fingers stay bodies of their own, moved along their axes (+y and -y of the hand)
    for m, (left, right) in ((opened, (0.02, 0.035)), (closed, (0.0, 0.0))):
        assert np.allclose(m.body("panda_leftfinger").pos, (0, left, 0.0584), atol=1e-15, rtol=0)
        assert np.allclose(m.body("panda_rightfinger").pos, (0, -right, 0.0584), atol=1e-15, rtol=0)


def urdf_masses(urdf: Path) -> dict[str, float]:
    root = ET.parse(urdf).getroot()
    return {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in root.iter("link")
        if link.find("inertial/mass") is not None
    }


def test_import_settings_leave_only_rigid_bodies(arm):
    urdf, locks = arm
    m = mujoco_model_from_urdf(urdf, locks, dt=2e-3)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert (m.ngeom, m.nmesh, m.neq, d.nefc) == (0, 0, 0, 0)  # no geometry, mimic or constraint rows
    assert not m.jnt_limited.any() and not m.jnt_actfrclimited.any()
    for field in (m.dof_damping, m.dof_frictionloss, m.dof_armature, m.jnt_stiffness):
        assert not np.any(field)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and m.opt.timestep == 2e-3
    assert np.array_equal(m.opt.gravity, [0, 0, -9.81])
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    # every link is a body of its own (static ones unfused) with the URDF's mass
    names = {m.body(b).name: m.body_mass[b] for b in range(1, m.nbody)}
    for link, mass in urdf_masses(urdf).items():
        if link != "world":
            assert names[link] == mass, link
    # one motor per moving joint: gain 1, no bias, no control or force clamp
    assert m.nu == m.nv
    for a in range(m.nu):
        assert m.actuator(a).name == m.joint(m.actuator_trnid[a, 0]).name
    assert np.all(m.actuator_gear[:, 0] == 1) and np.all(m.actuator_gainprm[:, 0] == 1)
    assert not m.actuator_biasprm.any() and not m.actuator_ctrllimited.any()
    assert not m.actuator_forcelimited.any()


def test_passive_motion_conserves_energy(arm):
    """No damping or friction is left: with zero torque the URDF's energy (Pinocchio's) stays
    constant up to RK4's error. Panda's URDF damping of 0.003 N m s/rad would lose ~1e-2 J here."""
    urdf, locks = arm
    plant = MujocoPlant(mujoco_model_from_urdf(urdf, locks))
    pm, pd = pinocchio_of(urdf, locks)
    rng = np.random.default_rng(3)
    plant.set_state(rng.uniform(-np.pi, np.pi, plant.n), rng.uniform(-1, 1, plant.n))
    log = plant.run(lambda t, q, qd: np.zeros(plant.n), 1000)
    energy = [
        pin.computeKineticEnergy(pm, pd, q, v) + pin.computePotentialEnergy(pm, pd, q)
        for q, v in zip(log.q, log.qd)
    ]
    assert np.abs(log.qd).max() > 3  # it really moved
    assert np.ptp(energy) < 1e-6 * abs(energy[0])


def classical_rk4(pm, pd, q, qd, tau, dt):
    def f(x):
        return np.concatenate([x[len(q) :], pin.aba(pm, pd, x[: len(q)], x[len(q) :], tau)])

    x = np.concatenate([q, qd])
    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_step_is_rk4_with_the_torque_held(arm):
    """MuJoCo's mj_step equals the classical RK4 of Pinocchio's aba with the same torque in all
    four stages: the zero-order hold of a controller sampled once per step."""
    urdf, locks = arm
    m = mujoco_model_from_urdf(urdf, locks, dt=1e-3)
    plant = MujocoPlant(m)
    pm, pd = pinocchio_of(urdf, locks)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, qd, tau = rng.uniform(-np.pi, np.pi, m.nq), rng.uniform(-3, 3, m.nv), rng.uniform(-20, 20, m.nv)
        plant.set_state(q, qd)
        plant.step(tau)
        expected = classical_rk4(pm, pd, q, qd, tau, 1e-3)
        assert np.abs(np.concatenate(plant.state()) - expected).max() < 1e-12 * np.abs(expected).max()


def test_ctrl_and_qfrc_applied_drive_alike():
    m = mujoco_model_from_urdf(robots_folder() / ARMS["ur5"][0])
    a, b = mujoco.MjData(m), mujoco.MjData(m)
    rng = np.random.default_rng(5)
    a.qpos[:] = b.qpos[:] = rng.uniform(-1, 1, m.nq)
    for _ in range(50):
        tau = rng.uniform(-50, 50, m.nv)
        a.ctrl[:], b.qfrc_applied[:] = tau, tau
        mujoco.mj_step(m, a)
        mujoco.mj_step(m, b)
    assert np.abs(a.qpos - b.qpos).max() < 1e-13 and np.abs(a.qvel - b.qvel).max() < 1e-12


def test_run_logs_a_zero_order_hold_in_the_controllers_joint_order():
    m = mujoco_model_from_urdf(robots_folder() / ARMS["ur5"][0])
    names = moving_joint_names(m)
    order = names[::-1]
    plant = MujocoPlant(m, order)
    assert [plant.joint_map[n].qpos for n in order] == [m.joint(n).qposadr[0] for n in order]
    seen = []

    def law(t, q, qd):
        seen.append((t, q.copy(), qd.copy()))
        return -20 * (q - 0.3) - 2 * qd

    plant.set_state(np.linspace(-1, 1, 6), np.zeros(6), t=0.5)
    log = plant.run(law, 40)
    assert log.t.shape == (41,) and log.q.shape == log.tau.shape == (41, 6)
    assert np.allclose(log.t, 0.5 + 1e-3 * np.arange(41), atol=1e-12, rtol=0)
    # the law saw exactly the logged state at the start of each step, in its own order
    for k, (t, q, qd) in enumerate(seen):
        assert t == log.t[k] and np.array_equal(q, log.q[k]) and np.array_equal(qd, log.qd[k])
        assert np.array_equal(log.q[k], log.qpos[k][[m.joint(n).qposadr[0] for n in order]])
    # the same run in MuJoCo's own order is the same trajectory, permuted
    natural = MujocoPlant(m)
    natural.set_state(np.linspace(-1, 1, 6)[::-1], np.zeros(6), t=0.5)
    other = natural.run(lambda t, q, qd: -20 * (q - 0.3) - 2 * qd, 40)
    assert np.array_equal(other.q[:, ::-1], log.q)


def test_plant_rejects_bad_input(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warnings to MUJOCO_LOG.TXT in the working folder
    m = mujoco_model_from_urdf(robots_folder() / ARMS["ur5"][0])
    with pytest.raises(ValueError, match="'nope' is not a hinge"):
        MujocoPlant(m, ["nope"])
    plant = MujocoPlant(m)
    with pytest.raises(ValueError, match="tau: expected 6"):
        plant.step(np.zeros(5))
    with pytest.raises(ValueError, match="law: expected 6 torques"):
        plant.run(lambda t, q, qd: 0.0, 3)
    with pytest.raises(FloatingPointError, match="BADCTRL"):  # MuJoCo would zero the torque
        plant.run(lambda t, q, qd: np.full(6, np.nan), 5)
    plant.set_state(np.zeros(6), np.zeros(6))  # a new start forgets the warning
    plant.run(lambda t, q, qd: np.zeros(6), 3)
    with pytest.raises(FloatingPointError, match="BADQACC|non-finite"):
        plant.run(lambda t, q, qd: np.full(6, 1e9), 500)


def test_urdf_input_errors(tmp_path):
    urdf = robots_folder() / ARMS["panda"][0]
    with pytest.raises(ValueError, match=r"panda.urdf: locks: 'panda_joint8' is not a moving joint"):
        mujoco_model_from_urdf(urdf, {"panda_joint8": 0.0})  # a fixed joint
    with pytest.raises(ValueError, match=r"locks\['panda_finger_joint1'\]: expected a finite number"):
        mujoco_model_from_urdf(urdf, {"panda_finger_joint1": float("nan")})
    bad = tmp_path / "bad.urdf"
    bad.write_text("<sdf/>")
    with pytest.raises(ValueError, match=r"bad.urdf: root element: expected 'robot'"):
        mujoco_model_from_urdf(bad)
    with pytest.raises(ValueError, match="not a readable URDF"):
        mujoco_model_from_urdf(tmp_path / "missing.urdf")


def test_mjcf_text_and_binary_round_trips(tmp_path):
    """The MJCF text reloads as the same plant up to MuJoCo's 6-digit number writer; the binary
    model reloads exactly."""
    urdf, locks = robots_folder() / ARMS["panda"][0], PANDA_LOCKS
    m = mujoco_model_from_urdf(urdf, locks)
    text = mujoco.MjModel.from_xml_string(mjcf_from_urdf(urdf, locks))
    exact = mujoco.MjModel.from_binary_path(str(save_model(m, tmp_path / "panda.mjb")))
    q = np.random.default_rng(2).uniform(-2, 2, m.nq)
    terms = [mujoco_terms(x, mujoco.MjData(x), q, np.ones(7), np.ones(7)) for x in (m, text, exact)]
    assert all(relative(a, b) < 1e-5 for a, b in zip(terms[1], terms[0]))
    assert all(np.array_equal(a, b) for a, b in zip(terms[2], terms[0]))
    assert moving_joint_names(text) == moving_joint_names(m) and text.opt.integrator == m.opt.integrator
    assert not text.jnt_limited.any() and not text.dof_damping.any() and not text.actuator_ctrllimited.any()


def test_mujoco_is_optional(monkeypatch):
    code = "import sys, coopgen.plants; print('mujoco' in sys.modules, 'sympy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
    monkeypatch.setitem(sys.modules, "mujoco", None)  # makes `import mujoco` fail
    with pytest.raises(ImportError, match="pip install mujoco"):
        import_mujoco()
