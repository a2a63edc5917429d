"""URDF import: UR5 and Panda from example-robot-data read as Pinocchio reads them (joint
placements, axes, merged inertias, limits); the TOML export reads back to the same description;
the number of base parameters is the rank of Pinocchio's regressor."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from coopgen_derive.derive.base_parameters import base_parameters
from coopgen_derive.derive.system import derive_arm
from coopgen_derive.describe.arm import JointLimits, load_arm
from coopgen_derive.describe.rigid import Body, Placement, matrix_rpy
from coopgen_derive.describe.toml_export import description_to_toml
from coopgen_derive.describe.urdf import load_urdf
from pinocchio_twin import description_model, urdf_model
from urdf_files import (
    PANDA,
    PANDA_LOCKS,
    SLIDER_ARM,
    SLIDER_LOCKS,
    SLIDER_TIP,
    UR5,
    example_robot,
    inertial,
    joint,
    link,
    robot,
    two_joint_arm,
)

ROBOTS = {
    "ur5": (UR5, {}, None),
    "ur5-tool0": (UR5, {}, "tool0"),
    "panda": (PANDA, PANDA_LOCKS, None),
    "panda-tcp": (PANDA, PANDA_LOCKS, "panda_hand_tcp"),
    "panda-open": (PANDA, {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.01}, "panda_hand_tcp"),
}


def _tensor(i: dict) -> np.ndarray:
    v = {k: float(x) for k, x in i.items()}
    return np.array([[v["xx"], v["xy"], v["xz"]], [v["xy"], v["yy"], v["yz"]], [v["xz"], v["yz"], v["zz"]]])


@pytest.mark.parametrize("case", sorted(ROBOTS))
def test_import_is_pinocchios_model(case):
    """Joint placements, joint axes (the joint's motion subspace), merged inertias (mass, lever,
    inertia about the CoM) and limits equal those of pin.buildModelFromUrdf (+ buildReducedModel
    with the same locks) to 1e-12."""
    relative, locks, tip = ROBOTS[case]
    path = example_robot(relative)
    desc = load_urdf(path, tip=tip, locks=locks)
    model, data = urdf_model(path, locks)
    assert desc.n == model.nv == model.njoints - 1
    assert desc.joint_names == [model.names[j] for j in range(1, model.njoints)]
    pin.computeJointJacobians(model, data, pin.neutral(model))
    for j, lk in enumerate(desc.links, start=1):
        placement = pin.SE3(pin.rpy.rpyToMatrix(*lk.joint_rpy), np.array(lk.joint_origin, dtype=float))
        np.testing.assert_allclose(
            placement.homogeneous, model.jointPlacements[j].homogeneous, rtol=0, atol=1e-12
        )
        axis = np.array(lk.joint_axis)
        motion = np.concatenate([axis, np.zeros(3)] if lk.joint_type == "prismatic" else [np.zeros(3), axis])
        local = pin.getJointJacobian(model, data, j, pin.LOCAL)[:, model.joints[j].idx_v]
        np.testing.assert_allclose(motion, local, rtol=0, atol=1e-12)
        inertia = model.inertias[j]
        assert float(lk.mass) == pytest.approx(inertia.mass, abs=1e-12)
        np.testing.assert_allclose(np.array(lk.com, dtype=float), inertia.lever, rtol=0, atol=1e-12)
        np.testing.assert_allclose(_tensor(lk.inertia), inertia.inertia, rtol=0, atol=1e-12)
        v = model.joints[j].idx_v
        assert (lk.limits.lower, lk.limits.upper) == (
            model.lowerPositionLimit[v],
            model.upperPositionLimit[v],
        )
        assert (lk.limits.velocity, lk.limits.effort) == (model.velocityLimit[v], model.effortLimit[v])
    if tip is not None:
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        tool = pin.SE3(pin.rpy.rpyToMatrix(*desc.tool_rpy), np.array(desc.tool_point, dtype=float))
        flange = data.oMi[model.njoints - 1].inverse() * data.oMf[model.getFrameId(tip)]
        np.testing.assert_allclose(tool.homogeneous, flange.homogeneous, rtol=0, atol=1e-12)


def test_panda_merges_hand_and_locked_fingers():
    """The hand and both fingers (locked) ride on link 7; the fingers' mass counts whatever their
    opening, and the frames without mass (link8, hand_tcp) are merged too."""
    desc = load_urdf(example_robot(PANDA), locks=PANDA_LOCKS)
    assert desc.name == "panda" and desc.n == 7
    assert set(desc.merged[6]) == {
        "panda_link7",
        "panda_link8",
        "panda_hand",
        "panda_hand_tcp",
        "panda_leftfinger",
        "panda_rightfinger",
    }
    assert float(desc.links[6].mass) == pytest.approx(0.735522 + 0.73 + 2 * 0.015, abs=1e-12)
    assert desc.tool_link == 6 and desc.tool_rpy == (0.0, 0.0, 0.0)
    assert load_urdf(example_robot(PANDA), locks=PANDA_LOCKS, name="arm7").name == "arm7"


def test_ur5_tool_frame_and_world_link():
    """UR5's root is the frame link 'world'; with --tip tool0 the tool frame is the flange."""
    desc = load_urdf(example_robot(UR5), tip="tool0")
    assert desc.base_link == "world" and desc.tip_link == "tool0"
    assert [float(x) for x in desc.tool_point] == [0.0, 0.0823, 0.0]
    assert desc.tool_rpy == (-1.57079632679, 0.0, 0.0)  # the file's own angles, not re-derived
    assert desc.links[0].limits == JointLimits(-6.28318530718, 6.28318530718, 3.15, 150.0)


def _same_links(ours, back) -> None:
    """Every field arm.py reads, equal (exact numbers, same floats)."""
    assert back.name == ours.name and back.title == ours.title and back.gravity == ours.gravity
    assert back.parameterization == ours.parameterization
    assert (back.tool_link, back.tool_point) == (ours.tool_link, ours.tool_point)
    for a, b in zip(ours.links, back.links, strict=True):
        assert (a.name, a.joint_origin, a.joint_rpy, a.joint_axis) == (
            b.name,
            b.joint_origin,
            b.joint_rpy,
            b.joint_axis,
        )
        assert (a.mass, a.com, a.inertia) == (b.mass, b.com, b.inertia)
    # Joint type, limits and tool rpy: compared here once arm.py reads them, in the tables below now.
    if any(b.joint_type != "revolute" or b.limits is not None for b in back.links) or back.tool_rpy != (
        0,
        0,
        0,
    ):
        assert [(a.joint_type, a.limits) for a in ours.links] == [
            (b.joint_type, b.limits) for b in back.links
        ]
        assert back.tool_rpy == ours.tool_rpy


def _same_new_keys(ours, table: dict) -> None:
    for a, raw in zip(ours.links, table["links"], strict=True):
        assert raw["joint"]["type"] == a.joint_type
        limits = raw["joint"].get("limits")
        assert (JointLimits(**limits) if limits is not None else None) == a.limits
    assert tuple(table["tool"]["rpy"]) == ours.tool_rpy


@pytest.mark.parametrize("case", ["ur5-tool0", "panda-tcp", "slider"])
def test_toml_export_reads_back(case, tmp_path):
    if case == "slider":
        path = tmp_path / "slider_arm.urdf"
        path.write_text(SLIDER_ARM)
        ours = load_urdf(path, tip=SLIDER_TIP, locks=SLIDER_LOCKS)
    else:
        relative, locks, tip = ROBOTS[case]
        ours = load_urdf(example_robot(relative), tip=tip, locks=locks)
    text = description_to_toml(ours)
    out = tmp_path / f"{ours.name}.toml"
    out.write_text(text)
    _same_links(ours, load_arm(out))
    _same_new_keys(ours, tomllib.loads(text))
    assert ours.path.name in text.splitlines()[0]  # the source is named


def test_deriving_the_toml_is_deriving_the_urdf(tmp_path):
    """Same H, C, G, Y and tool kinematics, term for term (a revolute arm: what arm.py reads today)."""
    path = tmp_path / "arm.urdf"
    path.write_text(
        robot(*two_joint_arm(link("tool"), joint("tool_joint", "fixed", "l2", "tool", xyz="0.3 0 0")))
    )
    ours = load_urdf(path, tip="tool")
    toml = tmp_path / "arm.toml"
    toml.write_text(description_to_toml(ours))
    a, b = derive_arm(ours, lagrangian=True), derive_arm(load_arm(toml), lagrangian=True)
    for key in ("H", "C", "G", "Y", "tool_position", "tool_jacobian"):
        assert getattr(a, key) == getattr(b, key), key
    assert a.param_sets == b.param_sets and a.param_names == b.param_names


def test_names_cannot_break_out_of_the_toml(tmp_path):
    """A link name with a newline, quotes and a backslash (XML character references) becomes an
    identifier, so the exported TOML reads back with no key the URDF did not have."""
    evil = "l2&#10;mass = 99 # &quot;\\"
    path = tmp_path / "names.urdf"
    path.write_text(robot(*two_joint_arm()).replace('"l2"', f'"{evil}"'))
    ours = load_urdf(path)
    assert ours.links[1].name == "l2_mass___99_____"
    toml = tmp_path / "names.toml"
    toml.write_text(description_to_toml(ours))
    back = load_arm(toml)
    assert [lk.name for lk in back.links] == [lk.name for lk in ours.links]
    assert back.links[1].mass == ours.links[1].mass != 99


@pytest.mark.parametrize("name", ["paper-arm", "general-3dof", "planar-2link"])
def test_toml_export_of_the_shipped_arms(name, tmp_path):
    """Named quantities, expressions, parameterisations, parameter sets and the IK branch survive."""
    ours = load_arm(Path(__file__).resolve().parent.parent / "derivation" / "models" / f"{name}.toml")
    out = tmp_path / f"{name}.toml"
    out.write_text(description_to_toml(ours))
    back = load_arm(out)
    _same_links(ours, back)
    assert back.quantities == ours.quantities and back.param_sets == ours.param_sets
    assert back.ik_branch == ours.ik_branch


@pytest.mark.parametrize("case,expected", [("ur5", 36), ("panda", 43)])
def test_base_parameter_count_is_the_rank_of_pinocchios_regressor(case, expected, tmp_path):
    """The exported description, rebuilt in Pinocchio, has as many base parameters (Gautier's method
    of the derivation) as Pinocchio's regressor of the URDF itself has rank; the counts are UR5's 36
    and Panda's 43. (derive_arm of UR5 and Panda finds the same counts; it takes 35 s and 74 s.)"""
    relative, locks, _ = ROBOTS[case]
    path = example_robot(relative)
    out = tmp_path / "arm.toml"
    out.write_text(description_to_toml(load_urdf(path, locks=locks)))
    ours, ours_data = description_model(load_arm(out))
    theirs, theirs_data = urdf_model(path, locks)
    rng = np.random.default_rng(5)
    rows_ours, rows_theirs = [], []
    for _ in range(150):
        q, qd, qdd = (
            rng.uniform(-np.pi, np.pi, theirs.nv),
            rng.uniform(-3, 3, theirs.nv),
            rng.uniform(-5, 5, theirs.nv),
        )
        rows_ours.append(pin.computeJointTorqueRegressor(ours, ours_data, q, qd, qdd).copy())
        rows_theirs.append(pin.computeJointTorqueRegressor(theirs, theirs_data, q, qd, qdd).copy())
    Y = np.vstack(rows_theirs)
    np.testing.assert_allclose(np.vstack(rows_ours), Y, rtol=0, atol=1e-9)
    rank = int(np.linalg.matrix_rank(Y, tol=1e-9 * np.linalg.norm(Y, 2)))
    assert len(base_parameters(np.vstack(rows_ours)).independent) == rank == expected


def test_rpy_of_a_matrix_rebuilds_it_near_gimbal_lock():
    rng = np.random.default_rng(0)
    worst = 0.0
    for k in range(3000):
        rpy = rng.uniform(-math.pi, math.pi, 3)
        if k % 2:
            rpy[1] = math.copysign(math.pi / 2, rpy[1]) - rng.choice(
                [0.0, 1e-13, 1e-9, 1e-6, 1e-3]
            ) * np.sign(rpy[1])
        R = pin.rpy.rpyToMatrix(*rpy)
        worst = max(worst, float(np.abs(pin.rpy.rpyToMatrix(*matrix_rpy(R)) - R).max()))
    assert worst < 1e-14


def test_bodies_join_by_the_parallel_axis_theorem():
    """Two point masses 1 and 3 kg at x = 0 and x = 0.4: CoM at 0.3, inertia about y through it
    1 * 0.3^2 + 3 * 0.1^2 = 0.12; turned 90 degrees about z, the same about x."""
    a = Body(1.0, np.zeros(3), np.zeros((3, 3)))
    b = Body(3.0, np.array([0.4, 0.0, 0.0]), np.zeros((3, 3)))
    joined = a + b
    np.testing.assert_allclose(joined.com, [0.3, 0, 0], atol=1e-15)
    np.testing.assert_allclose(np.diag(joined.inertia), [0, 0.12, 0.12], atol=1e-15)
    turned = joined.moved(Placement.of((0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2)))
    np.testing.assert_allclose(turned.com, [0, 0.3, 0], atol=1e-15)
    np.testing.assert_allclose(np.diag(turned.inertia), [0.12, 0, 0.12], atol=1e-15)
    assert joined.about_axis(np.zeros(3), np.array([0.0, 0.0, 1.0])) == pytest.approx(1.2 * 0.4, abs=1e-15)


def test_frame_links_and_massless_links_between_joints_are_accepted(tmp_path):
    """As Pinocchio accepts them: a frame link (no inertial) between two joints, carried by the
    mass below it, and an inertial-less tip."""
    path = tmp_path / "frames.urdf"
    path.write_text(
        robot(
            link("base"),
            link("mid"),
            link("l2", inertial(0.5, "0.1 0 0")),
            link("tip"),
            joint("j1", "revolute", "base", "mid"),
            joint("j2", "revolute", "mid", "l2", axis="0 1 0"),
            joint("tip_joint", "fixed", "l2", "tip", xyz="0.2 0 0"),
        )
    )
    desc = load_urdf(path)
    assert [float(lk.mass) for lk in desc.links] == [0.0, 0.5]
    model, _ = urdf_model(path)
    assert model.nv == 2 and model.inertias[1].mass == 0.0
