"""Two arms from their URDFs welded to one free box in MuJoCo: the cell keeps each arm's own
dynamics, a consistent start found by inverse kinematics on MuJoCo's sites, the welds' residual
over a second of free fall, and the weld forces read as the wrenches on the box (checked against
the box's Newton-Euler equations)."""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from coopgen.plants import (  # noqa: E402
    BoxBody,
    MujocoPlant,
    TwoArmCell,
    mujoco_model_from_urdf,
    solve_site_pose,
    two_arm_cell,
    two_arm_cell_mjcf,
    weld_residual,
    weld_wrench,
)
from coopgen.plants.mujoco_cell import weld_rows  # noqa: E402

DT = 1e-3
FINGERS = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}


def pose(R: np.ndarray | None = None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = np.eye(3) if R is None else R, p
    return out


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


# A 2 kg box, its centre of mass off the centre and its inertia with products, so that the
# Newton-Euler check below sees every term.
TILT = rot_z(0.3) @ rot_y(0.2)
BOX = BoxBody(
    mass=2.0,
    size=(0.3, 0.2, 0.1),
    com=(0.01, -0.005, 0.004),
    inertia=tuple(map(tuple, TILT @ np.diag([0.009, 0.017, 0.021]) @ TILT.T)),
)


@dataclass(frozen=True)
class Setup:
    """Bases facing each other (arm b turned by pi about z), the box between the tool flanges,
    each tool's z axis into the box: by symmetry both arms take the same joint angles."""

    urdf: str
    distance: float
    height: float
    guess: tuple[float, ...]
    tool: str
    locks: dict[str, float] | None = None


SETUPS = {
    "ur5": Setup("ur_description/urdf/ur5_robot.urdf", 1.0, 0.3, (0, -1.2, 1.8, -2.2, -1.57, 0), "tool0"),
    "panda": Setup(
        "panda_description/urdf/panda.urdf",
        1.2,
        0.5,
        (-0.63, -0.91, 0.63, -2.66, 2.69, 2.72, 1.70),
        "panda_hand_tcp",
        FINGERS,
    ),
}


def robots_folder() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


@dataclass
class Built:
    cell: TwoArmCell
    urdf: Path
    setup: Setup
    box_pose: np.ndarray
    q0: np.ndarray  # both arms, arm a first


def grasps() -> list[np.ndarray]:
    a = pose(rot_y(np.pi / 2), (-BOX.size[0] / 2, 0, 0))
    return [a, pose(rot_z(np.pi)) @ a]


@pytest.fixture(scope="module", params=sorted(SETUPS))
def built(request: pytest.FixtureRequest) -> Built:
    s = SETUPS[request.param]
    urdf = robots_folder() / s.urdf
    bases = [pose(), pose(rot_z(np.pi), (s.distance, 0, 0))]
    box_pose = pose(p=(s.distance / 2, 0, s.height))
    cell = two_arm_cell(
        urdf,
        urdf,
        bases,
        BOX,
        grasps(),
        box_pose=box_pose,
        locks=(s.locks, s.locks),
        tool_frames=(s.tool,) * 2,
    )
    q_a = solve_site_pose(cell.model, cell.tool_sites[0], box_pose @ grasps()[0], cell.arm_joints[0], s.guess)
    return Built(cell, urdf, s, box_pose, np.concatenate([q_a, q_a]))


def start(b: Built) -> MujocoPlant:
    plant = MujocoPlant(b.cell.model, b.cell.joints)
    box = b.cell.model.joint(b.cell.box_joint)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, b.box_pose[:3, :3].reshape(-1))
    plant.data.qpos[box.qposadr[0] : box.qposadr[0] + 7] = np.concatenate([b.box_pose[:3, 3], quat])
    plant.set_state(b.q0, np.zeros(len(b.q0)))
    return plant


def worst_residual(cell: TwoArmCell, data) -> np.ndarray:
    return np.max([weld_residual(cell.model, data, w) for w in cell.welds], axis=0)


def test_cell_keeps_each_arms_dynamics(built):
    cell, m = built.cell, built.cell.model
    arm = mujoco_model_from_urdf(built.urdf, built.setup.locks)
    n = arm.nv
    assert len(cell.arm_joints[0]) == len(cell.arm_joints[1]) == n and m.nu == 2 * n
    assert m.nv == 2 * n + 6 and m.neq == 2 and np.all(m.eq_objtype == mujoco.mjtObj.mjOBJ_SITE)
    assert np.allclose(m.eq_solref, [2 * DT, 1.0]) and np.all(m.eq_solimp[:, :2] == 0.9999)
    box = m.body(cell.box_body)
    assert box.mass[0] == BOX.mass and np.allclose(box.ipos, BOX.com)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, box.iquat)
    R = R.reshape(3, 3)
    assert np.allclose(R @ np.diag(box.inertia) @ R.T, BOX.inertia_matrix(), atol=1e-15, rtol=0)
    # each arm's block of the cell's mass matrix is the arm's own, at any configuration
    rng = np.random.default_rng(4)
    d, d_arm = mujoco.MjData(m), mujoco.MjData(arm)
    M, M_arm = np.zeros((m.nv, m.nv)), np.zeros((n, n))
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 2 * n)
        d.qpos[: 2 * n] = q  # the arms' hinges come first, the box's free joint last
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        for k in range(2):
            d_arm.qpos[:] = q[k * n : (k + 1) * n]
            mujoco.mj_forward(arm, d_arm)
            mujoco.mj_fullM(arm, d_arm, M_arm)
            block = M[k * n : (k + 1) * n, k * n : (k + 1) * n]
            assert np.abs(block - M_arm).max() < 1e-14 * np.abs(M_arm).max()
        assert not M[:n, n : 2 * n].any()  # the arms are coupled only through the welds


def test_start_is_consistent_and_symmetric(built):
    cell = built.cell
    q_b = solve_site_pose(
        cell.model, cell.tool_sites[1], built.box_pose @ grasps()[1], cell.arm_joints[1], built.setup.guess
    )
    n = len(q_b)
    assert np.abs(q_b - built.q0[n:]).max() < 1e-9
    plant = start(built)
    assert np.all(worst_residual(cell, plant.data) < 1e-12)


def test_weld_residual_over_a_second_of_free_fall(built):
    """Zero torques: arms and box fall together as one closed chain, joints whipping up to 30 (UR5)
    and 52 (Panda) rad/s. Measured at dt = 1e-3 with the stiffest welds (see
    coopgen.plants.mujoco_cell), max over both welds, (m, rad):
    first 0.3 s (joint speeds below 10 rad/s): UR5 9.0e-8, 4.6e-7; Panda 7.4e-7, 1.2e-6;
    whole second: UR5 3.2e-6, 1.1e-5; Panda 2.1e-5, 2.9e-5.
    The residual falls as dt^2 (dt = 5e-4: 4x smaller)."""
    plant = start(built)
    n = plant.n
    history = []

    def zero(t, q, qd):
        history.append(worst_residual(built.cell, plant.data))
        return np.zeros(n)

    log = plant.run(zero, 1000)
    history = np.array(history)
    print(f"{built.setup.urdf}: first 0.3 s {history[:301].max(axis=0)}, 1 s {history.max(axis=0)}")
    assert np.abs(log.q - built.q0).max() > 1.0 and np.abs(log.qd).max() > 10  # it really fell
    assert np.all(history[:301].max(axis=0) < [1e-6, 3e-6])
    assert np.all(history.max(axis=0) < [5e-5, 5e-5])


def test_weld_residual_while_holding(built):
    """Joint PD around the start through the arms' own mass matrix and bias forces (the box's
    weight left to the PD): the sag of the soft welds under load (measured: UR5 3.1e-9 m and
    2.1e-7 rad, Panda 4.0e-9 m and 3.4e-7 rad)."""
    plant = start(built)
    cell, m, d = built.cell, built.cell.model, plant.data
    dofs = np.array([plant.joint_map[j].dof for j in cell.joints])
    M = np.zeros((m.nv, m.nv))
    history = []

    def hold(t, q, qd):
        history.append(worst_residual(cell, d))
        mujoco.mj_fullM(m, d, M)
        return d.qfrc_bias[dofs] + M[np.ix_(dofs, dofs)] @ (-100 * (q - built.q0) - 20 * qd)

    log = plant.run(hold, 500, forward=True)
    print(
        f"{built.setup.urdf}: holding {np.max(history, axis=0)}, joints moved {np.ptp(log.q, axis=0).max()}"
    )
    assert np.all(np.max(history, axis=0) < [1e-8, 2e-6])


def box_newton_euler(m, d, cell: TwoArmCell, wrenches: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(m a_c - sum F - m g, I alpha + w x I w - sum M_c) of the box, in world axes, from its free
    joint's velocity and acceleration and the wrenches given at the grasp sites."""
    joint = m.joint(cell.box_joint)
    body, dof = joint.bodyid[0], joint.dofadr[0]
    R = d.xmat[body].reshape(3, 3)
    omega, alpha = R @ d.qvel[dof + 3 : dof + 6], R @ d.qacc[dof + 3 : dof + 6]
    r = R @ m.body_ipos[body]
    com = d.xpos[body] + r
    a_com = d.qacc[dof : dof + 3] + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
    inertia = R @ BOX.inertia_matrix() @ R.T
    force = sum(w[:3] for w in wrenches)
    moment = sum(
        w[3:] + np.cross(d.site_xpos[m.site(g).id] - com, w[:3]) for w, g in zip(wrenches, cell.grasp_sites)
    )
    return (
        BOX.mass * a_com - force - BOX.mass * m.opt.gravity,
        inertia @ alpha + np.cross(omega, inertia @ omega) - moment,
    )


def test_weld_forces_are_the_wrenches_on_the_box(built):
    cell, m = built.cell, built.cell.model
    plant = start(built)
    log = plant.run(lambda t, q, qd: np.zeros(plant.n), 600)
    d = mujoco.MjData(m)
    for k in range(0, 601, 60):
        d.qpos[:], d.qvel[:] = log.qpos[k], log.qvel[k]
        mujoco.mj_forward(m, d)
        wrenches = [weld_wrench(m, d, w) for w in cell.welds]
        force_error, moment_error = box_newton_euler(m, d, cell, wrenches)
        scale = max(np.abs(w).max() for w in wrenches)
        assert np.abs(force_error).max() < 1e-9 * scale and np.abs(moment_error).max() < 1e-9 * scale
        # the cheap reading: the box receives minus the translational rows' force, and minus half
        # the rotational rows' force turned from the grasp frame into world axes, the sign flipped
        # when the two sites' quaternions lie in opposite hemispheres (MuJoCo's rotational rows
        # are built from q_grasp^-1 q_tool)
        for w, weld, tool, site in zip(wrenches, cell.welds, cell.tool_sites, cell.grasp_sites):
            f = d.efc_force[weld_rows(m, d, weld)]
            assert np.abs(w[:3] + f[:3]).max() < 1e-12 * scale
            q_tool, q_grasp = d.site_xquat[m.site(tool).id], d.site_xquat[m.site(site).id]
            hemisphere = np.sign(q_tool @ q_grasp)
            grasp_axes = d.site_xmat[m.site(site).id].reshape(3, 3)
            assert np.abs(w[3:] + hemisphere * 0.5 * grasp_axes @ f[3:]).max() < 1e-5 * scale


def test_cell_mjcf_text_compiles(built):
    s = built.setup
    bases = [pose(), pose(rot_z(np.pi), (s.distance, 0, 0))]
    text = two_arm_cell_mjcf(
        built.urdf, built.urdf, bases, BOX, grasps(), locks=(s.locks, s.locks), tool_frames=(s.tool,) * 2
    )
    m = mujoco.MjModel.from_xml_string(text)
    assert (m.nv, m.nu, m.neq) == (built.cell.model.nv, built.cell.model.nu, 2)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and m.opt.timestep == DT


def test_cell_input_errors():
    urdf = robots_folder() / SETUPS["ur5"].urdf
    good = [pose(), pose(rot_z(np.pi), (1, 0, 0))]
    with pytest.raises(ValueError, match=r"base_poses\[1\]: expected a finite 4x4"):
        two_arm_cell(urdf, urdf, [pose(), np.eye(3)], BOX, grasps())
    skew = pose()
    skew[0, 1] = 0.5
    with pytest.raises(ValueError, match=r"grasps\[0\]: the rotation block is not a rotation"):
        two_arm_cell(urdf, urdf, good, BOX, [skew, pose()])
    with pytest.raises(ValueError, match="tool_frames: no link named 'flange'"):
        two_arm_cell(urdf, urdf, good, BOX, grasps(), tool_frames=("flange", "tool0"))
    with pytest.raises(ValueError, match="box.mass: expected a positive mass"):
        two_arm_cell(urdf, urdf, good, BoxBody(0.0, (0.1, 0.1, 0.1)), grasps())
    with pytest.raises(ValueError, match="prefixes: expected two different"):
        two_arm_cell(urdf, urdf, good, BOX, grasps(), prefixes=("a/", "a/"))
