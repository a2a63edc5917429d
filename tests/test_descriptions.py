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
