"""Cell descriptions (kind = "cell"): the shipped ones read, and every refusal one line naming the
file, the field and the value: the reader's (fields, over-constrained arms, arms with a motion no
coordinate describes) and the derivation's (a grasp out of reach, a singular nominal pose, grasps
that leave an object motion uncontrolled)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from cells import CELLS, cell_folder
from coopgen_derive.derive.object_cell import derive_cell
from coopgen_derive.describe.cell import load_cell
from coopgen_derive.describe.fields import DescriptionError

from coopgen import load_model

ROOT = Path(__file__).resolve().parent.parent


def variant(tmp_path: Path, name: str, *edits: tuple[str, str]) -> Path:
    text = (CELLS / f"{name}.toml").read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_shipped_cells_read() -> None:
    for name, n, posture in (("two-ur5", 6, []), ("two-panda", 7, ["panda_joint3"])):
        desc = load_cell(CELLS / f"{name}.toml")
        assert [a.n for a in desc.arms] == [n, n]
        assert [[a.joint_names[j] for j in a.posture] for a in desc.arms] == [posture, posture]
        assert [g.kind for g in desc.grasps] == ["rigid", "rigid"]
        assert np.allclose(desc.grasps[1].R @ desc.grasps[0].R.T, np.diag([-1, -1, 1]))  # facing
        assert desc.arms[1].yaw == pytest.approx(np.pi) and desc.gravity == 9.81


FIELD_ERRORS = [
    ("two-ur5", [('rpy = [0, 0, "pi"] }', 'rpy = [0, 0.1, "pi"] }')], "arms[1].base.rpy", "yaw"),
    (
        "two-ur5",
        [("seed = [-0.317, -1.852, 2.287, -2.005, -1.571, -1.888]", "seed = [0, 1]")],
        "arms[0].seed",
        "6 joint values",
    ),
    (
        "two-panda",
        [('posture = ["panda_joint3"]', 'posture = ["elbow"]')],
        "arms[0].posture[0]",
        "no such joint",
    ),
    (
        "two-ur5",
        [('type = "rigid"\nat = [-0.15, 0, 0.05]', 'type = "point"\nat = [-0.15, 0, 0.05]')],
        "grasps[0].rpy",
        "no orientation",
    ),  # fmt: skip
    ("two-ur5", [('arm = "right"', 'arm = "left"')], "grasps[1].arm", "already has a grasp"),
    ("two-ur5", [('kind = "cell"', 'kind = "cooperative"')], "kind", "expected 'cell'"),
    (
        "two-ur5",
        [('tip = "tool0"', 'tip = "tool0"\ndescription = "x.toml"')],
        "arms[0].description",
        "either description",
    ),  # fmt: skip
    ("two-ur5", [("mass = 2.0", "mass = -2.0")], "object.mass", "mass must be > 0"),
    ("two-ur5", [("zz = 0.021666666666666667", "zz = 0.05")], "object.inertia", "triangle inequality"),
]


@pytest.mark.parametrize(("name", "edits", "field", "why"), FIELD_ERRORS)
def test_field_errors_name_the_file_the_field_and_the_value(tmp_path, name, edits, field, why) -> None:
    path = variant(tmp_path, name, *edits)
    with pytest.raises(DescriptionError) as info:
        load_cell(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: field '{field}'") and why in message


def test_a_redundant_arm_without_a_posture_joint_leaves_a_motion_no_coordinate_describes(tmp_path) -> None:
    path = variant(tmp_path, "two-panda", ('posture = ["panda_joint3"]', "posture = []"))
    with pytest.raises(
        DescriptionError, match=r"arms\[0\]\.posture.*7 joints and a rigid grasp.*exactly 1 posture"
    ):
        load_cell(path)
    path = variant(
        tmp_path, "two-panda", ('posture = ["panda_joint3"]', 'posture = ["panda_joint3", "panda_joint5"]')
    )
    with pytest.raises(DescriptionError, match=r"only 1 posture joint\(s\) are free"):
        load_cell(path)


def test_a_three_joint_arm_cannot_hold_a_rigid_grasp(tmp_path) -> None:
    shutil.copy(ROOT / "derivation" / "models" / "paper-arm.toml", tmp_path / "paper-arm.toml")
    arm = 'package = "example-robot-data"\nfile = "robots/ur_description/urdf/ur5_robot.urdf"\ntip = "tool0"'
    path = variant(
        tmp_path,
        "two-ur5",
        (arm, 'description = "paper-arm.toml"'),
        ("seed = [-0.317, -1.852, 2.287, -2.005, -1.571, -1.888]", "seed = [0, 1, -1.5]"),
    )
    with pytest.raises(
        DescriptionError, match=r"grasps\[0\]\.type.*over-constrains the chain: arm 'left' has 3 joints"
    ):
        load_cell(path)


def test_a_grasp_out_of_reach_is_refused(tmp_path) -> None:
    path = variant(tmp_path, "two-ur5", ("origin = [0.5, 0, 0.2]", "origin = [0.5, 0, 2.5]"))
    with pytest.raises(DescriptionError) as info:
        derive_cell(path, {})
    assert re.search(
        r"field 'grasps\[0\]\.at'.*arm 'left' cannot reach its grasp at the nominal pose", str(info.value)
    )


def test_a_singular_nominal_pose_is_refused(tmp_path) -> None:
    """Joints 1, 3, 5 of the nominal pose are 0 (the arm in a vertical plane): joints 2, 4 and 6
    alone move the hand in that plane, so with joint 2 held as the posture the other six cannot."""
    exact = load_model(cell_folder("two-panda")).info.cell.arms[0].q_nominal  # seed on the pose itself
    seed = "seed = [0, -0.643, 0, -2.618, 0, 1.974, 0.785]"
    path = variant(
        tmp_path,
        "two-panda",
        ('posture = ["panda_joint3"]', 'posture = ["panda_joint2"]'),
        (seed, f"seed = {[float(v) for v in exact]}"),
    )
    with pytest.raises(
        DescriptionError, match=r"field 'object\.nominal'.*arm 'left' is singular at the nominal"
    ):
        derive_cell(path, {})


def test_two_point_contacts_leave_the_object_uncontrolled(tmp_path) -> None:
    point = (
        'type = "rigid"\nat = [-0.15, 0, 0.05]\nrpy = ["pi", 0, 0]',
        'type = "point"\nat = [-0.15, 0, 0.05]',
    )
    point_b = (
        'type = "rigid"\nat = [0.15, 0, 0.05]\nrpy = ["pi", 0, "pi"]',
        'type = "point"\nat = [0.15, 0, 0.05]',
    )
    wrists = 'posture = ["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]'
    left, right = "base = { origin = [0, 0, 0]", "base = { origin = [1.0, 0, 0]"
    path = variant(
        tmp_path, "two-ur5", point, point_b, (left, f"{wrists}\n{left}"), (right, f"{wrists}\n{right}")
    )
    with pytest.raises(DescriptionError, match=r"field 'grasps'.*uncontrolled motion"):
        derive_cell(path, {})
