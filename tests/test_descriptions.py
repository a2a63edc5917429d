"""Bad descriptions are rejected with a message naming the file, the field and the value.

Each case edits one line of a copy of paper-arm.toml's text, so the rest of the file is valid.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from coopgen_derive.describe.arm import load_arm
from coopgen_derive.describe.fields import DescriptionError

MODELS = Path(__file__).resolve().parent.parent / "derivation" / "models"
BASE = (MODELS / "paper-arm.toml").read_text()

LINK2_INERTIA = 'inertia = { xx = 0, yy = "I2", zz = "I2" }'
LINK3_AXIS = 'joint = { origin = ["l2", 0, 0], axis = [0, -1, 0] }'

# id: (text to replace, replacement, field the message must name, value it must show, why)
CASES = {
    "missing-field": (
        'mass = "m2"\n',
        "",
        "links[1].mass",
        None,
        "is missing",
    ),
    "negative-mass": (
        'mass = "m3"',
        "mass = -1.5",
        "links[2].mass",
        "-1.5",
        "mass must be >= 0",
    ),
    "negative-mass-by-quantity": (
        "m2 = 3.0 ",
        "m2 = -3.0 ",
        "links[1].mass",
        "'m2'",
        "evaluates to -3.0",
    ),
    "inertia-not-psd": (
        LINK2_INERTIA,
        "inertia = { xx = 0.01, yy = 0.04, zz = 0.04, xy = 0.05 }",
        "links[1].inertia",
        "0.05",
        "not positive semi-definite",
    ),
    "inertia-negative-moment": (
        LINK2_INERTIA,
        'inertia = { xx = -0.001, yy = "I2", zz = "I2" }',
        "links[1].inertia",
        "-0.001",
        "not positive semi-definite",
    ),
    # Table I's printed object inertias: no rigid body has them.
    "triangle-inequality": (
        LINK2_INERTIA,
        "inertia = { xx = 0.01, yy = 0.0017, zz = 0.12 }",
        "links[1].inertia",
        "0.12",
        "triangle inequality",
    ),
    "zero-joint-axis": (
        LINK3_AXIS,
        'joint = { origin = ["l2", 0, 0], axis = [0, 0, 0] }',
        "links[2].joint.axis",
        "[0, 0, 0]",
        "must not be zero",
    ),
    "non-unit-joint-axis": (
        LINK3_AXIS,
        'joint = { origin = ["l2", 0, 0], axis = [0, -2, 0] }',
        "links[2].joint.axis",
        "[0, -2, 0]",
        "unit vector",
    ),
    "param-set-wrong-length": (
        "table2 = [0.03, 0.16, 0.16, 0.06, 0.03, 0.6, 0.4, 0.15]",
        "table2 = [0.03, 0.16, 0.16, 0.06, 0.03, 0.6, 0.4]",
        "param_sets.table2",
        "[0.03, 0.16, 0.16, 0.06, 0.03, 0.6, 0.4]",
        "has 7 entries, the parameter vector has 8",
    ),
    "unknown-quantity": (
        'com = ["lc3", 0, 0]',
        'com = ["lc9", 0, 0]',
        "links[2].com[0]",
        "lc9",
        "unknown quantity lc9",
    ),
    "unknown-quantity-in-parameter": (
        'pi7 = "m3*l2"',
        'pi7 = "m3*l7"',
        "parameters.expressions.pi7",
        "m3*l7",
        "unknown quantity l7",
    ),
    "bad-expression": (
        'mass = "m3"',
        'mass = "m3 *"',
        "links[2].mass",
        "m3 *",
        "not an expression",
    ),
    "rpy-not-numbers": (
        LINK3_AXIS,
        'joint = { origin = ["l2", 0, 0], rpy = [0, "x"], axis = [0, -1, 0] }',
        "links[2].joint.rpy",
        "[0, 'x']",
        "expected 3 finite numbers",
    ),
    "tool-link-unknown": (
        'link = "q3"',
        'link = "q4"',
        "tool.link",
        "q4",
        "no such link",
    ),
    "negative-gravity": (
        "gravity = 9.81",
        "gravity = -9.81",
        "gravity",
        "-9.81",
        ">= 0",
    ),
}


def _edited(tmp_path, old: str, new: str):
    assert BASE.count(old) == 1, f"the base text must contain {old!r} exactly once"
    path = tmp_path / "edited-arm.toml"
    path.write_text(BASE.replace(old, new))
    return path


def test_the_base_is_valid(tmp_path):
    path = tmp_path / "edited-arm.toml"
    path.write_text(BASE)
    assert load_arm(path).n == 3


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_bad_description_is_rejected(case, tmp_path):
    old, new, field, value, why = CASES[case]
    path = _edited(tmp_path, old, new)
    with pytest.raises(DescriptionError) as err:
        load_arm(path)
    message = str(err.value)
    assert str(path) in message
    assert f"'{field}'" in message
    if value is not None:
        assert value in message, message
    assert why in message, message


def test_bad_toml_names_the_file_and_the_line(tmp_path):
    path = _edited(tmp_path, "d1 = 0.5     # m, shoulder height", "d1 = = 0.5")
    with pytest.raises(DescriptionError) as err:
        load_arm(path)
    message = str(err.value)
    assert str(path) in message and "not valid TOML" in message
    line = 1 + BASE.splitlines().index(next(s for s in BASE.splitlines() if s.startswith("d1 =")))
    assert f"line {line}" in message, message


def test_description_error_is_a_value_error():
    assert issubclass(DescriptionError, ValueError)


@pytest.mark.parametrize("name", ["general-3dof", "planar-2link"])
def test_descriptions_parse_as_written(name):
    """The parsed links hold the file's own numbers (the Pinocchio twin is built from the parse,
    so a parse that swapped or dropped entries must be caught here)."""
    path = MODELS / f"{name}.toml"
    raw = tomllib.loads(path.read_text())
    desc = load_arm(path)
    quantities = raw.get("quantities", {})

    def value(x):
        return quantities[x] if isinstance(x, str) else x

    assert [link.name for link in desc.links] == [r["name"] for r in raw["links"]]
    for link, r in zip(desc.links, raw["links"]):
        assert desc.numeric(link.mass) == value(r["mass"])
        assert [desc.numeric(c) for c in link.com] == [value(c) for c in r["com"]]
        assert [desc.numeric(c) for c in link.joint_origin] == [value(c) for c in r["joint"]["origin"]]
        assert list(link.joint_rpy) == list(r["joint"].get("rpy", [0, 0, 0]))
        assert list(link.joint_axis) == list(r["joint"]["axis"])
        for key in ("xx", "yy", "zz", "xy", "xz", "yz"):
            assert desc.numeric(link.inertia[key]) == value(r["inertia"].get(key, 0)), (link.name, key)


def test_general_arm_has_what_it_claims():
    """Products of inertia, CoMs off the joint axes, a turned joint frame and a skew axis."""
    desc = load_arm(MODELS / "general-3dof.toml")
    assert desc.parameterization.expressions is None  # standard parameters
    for link in desc.links:
        assert all(desc.numeric(link.inertia[k]) != 0 for k in ("xy", "xz", "yz"))
        com = np.array([desc.numeric(c) for c in link.com])
        axis = np.array(link.joint_axis)
        assert np.linalg.norm(np.cross(com, axis)) > 0.01
    assert any(any(v != 0 for v in link.joint_rpy) for link in desc.links)
    assert any(np.count_nonzero(link.joint_axis) == 3 for link in desc.links)


# --- what the shipped descriptions parse to ------------------------------------------------------
def test_parameter_expressions_parse_to_the_polynomials_written() -> None:
    """Each [parameters] expression is the sympy polynomial it spells, built here by hand."""
    import sympy as sp

    s = {n: sp.Symbol(n, real=True) for n in "m1 m2 m3 l1 l2 lc1 lc2 lc3 I1 I2 I3 Id".split()}
    desc = load_arm(MODELS / "paper-arm.toml")
    assert desc.parameterization.names == [f"pi{k}" for k in range(1, 9)]
    assert desc.parameterization.expressions == [
        s["Id"],
        s["m2"] * s["lc2"] ** 2 + s["I2"],
        s["m3"] * s["l2"] ** 2,
        s["m3"] * s["l2"] * s["lc3"],
        s["m3"] * s["lc3"] ** 2 + s["I3"],
        s["m2"] * s["lc2"],
        s["m3"] * s["l2"],
        s["m3"] * s["lc3"],
    ]
    planar = load_arm(MODELS / "planar-2link.toml")
    theta1 = s["m1"] * s["lc1"] ** 2 + s["m2"] * (s["l1"] ** 2 + s["lc2"] ** 2) + s["I1"] + s["I2"]
    assert planar.parameterization.expressions[0] == theta1


def test_cooperative_angles_and_factors_are_exact() -> None:
    import sympy as sp
    from coopgen_derive.describe.cooperative import load_cooperative

    facing = load_cooperative(MODELS / "facing.toml")
    assert [arm.yaw for arm in facing.arms] == [0, sp.pi]
    paper = load_cooperative(MODELS / "paper.toml")
    m2, lc2, I2 = sp.symbols("m2 lc2 I2", real=True)
    assert paper.parameterization.expressions[1] == 2 * m2 * lc2**2 + 2 * I2
    assert paper.obj.motion == "translation" and paper.friction_mu == 0.15


# --- the keys a URDF import writes -----------------------------------------------------------
def test_joint_type_limits_and_tool_rpy_are_read(tmp_path):
    from coopgen_derive.describe.arm import JointLimits

    text = BASE.replace(
        LINK3_AXIS,
        'joint = { origin = ["l2", 0, 0], axis = [0, -1, 0], type = "prismatic", '
        "limits = { lower = -0.5, upper = 0.25, velocity = 2.0, effort = 150 } }",
    ).replace('point = ["l3", 0, 0]', 'point = ["l3", 0, 0]\nrpy = [0.1, -0.2, 3.0]')
    text = text.replace(
        'joint = { origin = [0, 0, "d1"], axis = [0, -1, 0] }',
        'joint = { origin = [0, 0, "d1"], axis = [0, -1, 0], limits = { effort = 87 } }',
    )
    path = tmp_path / "urdf-keys.toml"
    path.write_text(text)
    desc = load_arm(path)
    assert [link.joint_type for link in desc.links] == ["revolute", "revolute", "prismatic"]
    assert desc.links[0].limits is None
    assert desc.links[1].limits == JointLimits(effort=87.0)
    assert desc.links[2].limits == JointLimits(lower=-0.5, upper=0.25, velocity=2.0, effort=150.0)
    assert desc.tool_rpy == (0.1, -0.2, 3.0)
    assert load_arm(MODELS / "paper-arm.toml").tool_rpy == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "limits, field, why",
    [
        ("{ lower = 1, upper = 0 }", "links[2].joint.limits", "lower 1 is above upper 0"),
        ("{ velocity = -1 }", "links[2].joint.limits.velocity", "0 < velocity"),
        ("{ effort = 0 }", "links[2].joint.limits.effort", "0 < effort"),
        ("{ effort = inf }", "links[2].joint.limits.effort", "0 < effort"),
        ('{ lower = "a" }', "links[2].joint.limits.lower", "finite number"),
        ("{ upper = 1e3 }", "links[2].joint.limits.upper", "|value| <= 100"),
        ("{ Lower = 1 }", "links[2].joint.limits.Lower", "did you mean 'lower'?"),
        ("[1, 2]", "links[2].joint.limits", "expected a table"),
    ],
)
def test_bad_joint_limits_are_rejected(limits, field, why, tmp_path):
    path = _edited(
        tmp_path, LINK3_AXIS, f'joint = {{ origin = ["l2", 0, 0], axis = [0, -1, 0], limits = {limits} }}'
    )
    with pytest.raises(DescriptionError) as err:
        load_arm(path)
    assert str(err.value).startswith(f"{path}: field '{field}' "), str(err.value)
    assert why in str(err.value), str(err.value)


# --- the bounds, at their edges ------------------------------------------------------------------
@pytest.mark.parametrize(
    "old, inside, outside, field",
    [
        ('mass = "m3"', "mass = 1e5", "mass = 100000.5", "links[2].mass"),
        ('com = ["lc3", 0, 0]', "com = [100, 0, 0]", "com = [100.001, 0, 0]", "links[2].com[0]"),
        ('point = ["l3", 0, 0]', "point = [-100, 0, 0]", "point = [-100.001, 0, 0]", "tool.point[0]"),
        ("gravity = 9.81", "gravity = 100", "gravity = 100.01", "gravity"),
        ("l3 = 0.3 ", "l3 = 0.3\nspare = -1e6\n", "l3 = 0.3\nspare = -1.0001e6\n", "quantities.spare"),
        (
            LINK3_AXIS,
            LINK3_AXIS.replace("axis", "rpy = [12.56, 0, 0], axis"),
            LINK3_AXIS.replace("axis", "rpy = [12.57, 0, 0], axis"),
            "links[2].joint.rpy",
        ),
    ],
)
def test_bounds_accept_their_edge_and_reject_beyond(old, inside, outside, field, tmp_path):
    load_arm(_edited(tmp_path, old, inside))
    with pytest.raises(DescriptionError) as err:
        load_arm(_edited(tmp_path, old, outside))
    message = str(err.value)
    assert f"field '{field}' = " in message, message
    assert "out of range" in message or (field == "gravity" and "<= 100 (m/s^2)" in message), message


# --- reading the file ---------------------------------------------------------------------------
def _message(path) -> str:
    with pytest.raises(DescriptionError) as err:
        load_arm(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    return message


def test_file_errors_are_one_line_naming_the_file(tmp_path):
    assert "no such file" in _message(tmp_path / "absent.toml")
    assert "is a directory" in _message(tmp_path)
    (tmp_path / "nul.toml").write_bytes(b"name = 'a'\x00")
    assert "binary file" in _message(tmp_path / "nul.toml")
    (tmp_path / "latin1.toml").write_bytes("title = 'Grübler'\n".encode("latin-1"))
    assert "not UTF-8 text (byte 11, line 1)" in _message(tmp_path / "latin1.toml")
    (tmp_path / "dup.toml").write_text("[tool]\nlink = 'a'\n[tool]\nlink = 'b'\n")
    assert "not valid TOML: Cannot declare ('tool',) twice (at line 3, column 6)" in _message(
        tmp_path / "dup.toml"
    )
    (tmp_path / "big.toml").write_bytes(b"# " + b"x" * (1 << 20) + b"\n")
    assert "larger than 1048576 bytes" in _message(tmp_path / "big.toml")


def test_a_fifo_is_not_opened(tmp_path):
    import os

    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    assert "not a regular file" in _message(fifo)  # opening it would block


def test_an_unreadable_file_is_named(tmp_path):
    import os

    if os.geteuid() == 0:
        pytest.skip("root reads every file")
    path = tmp_path / "secret.toml"
    path.write_text(BASE)
    path.chmod(0)
    assert "cannot read: Permission denied" in _message(path)


def test_a_byte_order_mark_is_not_an_error(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    assert load_arm(path).n == 3


def test_description_kind(tmp_path):
    from coopgen_derive.describe.files import description_kind

    assert description_kind(MODELS / "paper-arm.toml") == "arm"
    assert description_kind(MODELS / "facing.toml") == "cooperative"
    (tmp_path / "nokind.toml").write_text("name = 'x'\n")
    assert description_kind(tmp_path / "nokind.toml") == "arm"
    (tmp_path / "robot.toml").write_text("kind = 'robot'\n")
    assert description_kind(MODELS / "ur5.toml") == "urdf"
    with pytest.raises(
        DescriptionError,
        match=r"robot\.toml: field 'kind' = 'robot': expected 'arm', 'cooperative', 'urdf' or",
    ):
        description_kind(tmp_path / "robot.toml")
