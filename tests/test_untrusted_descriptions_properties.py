"""Property-based checks of description reading (the (c) part of test_untrusted_descriptions.py).

Random valid arms (1-2 links, random geometry, box inertias) parse and derive to an H that is
finite, symmetric positive definite and equal to Pinocchio's at a random q. Random mutations of the
shipped descriptions (a key dropped or misspelt, a value replaced by a string, NaN, inf, a huge
number, random unicode, a wrong type), random strings as expressions and random file contents
either parse to finite numbers or raise DescriptionError whose message is one line starting with
the file: never another exception, a hang or a non-finite number.
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from coopgen_derive.describe.arm import ArmDescription, load_arm, parse_arm
from coopgen_derive.describe.cooperative import CooperativeDescription, parse_cooperative
from coopgen_derive.describe.fields import DescriptionError
from description_error_cases import MODELS, assert_one_line, toml_string
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ARM_TEXT = (MODELS / "paper-arm.toml").read_text()
COOP_TEXT = (MODELS / "paper.toml").read_text()


def _toml_value(v) -> str:
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (int, bool)):
        return str(v).lower()
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"


def to_toml(data: dict) -> str:
    """The TOML text of a description dict (top-level scalars, tables, and arrays of tables)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, (dict, list))]
    for key, value in data.items():
        if isinstance(value, dict):
            lines += [f"[{key}]"] + [f"{k} = {_toml_value(v)}" for k, v in value.items()]
        elif isinstance(value, list):
            for entry in value:
                lines += [f"[[{key}]]"] + [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"


finite = st.floats(-0.5, 0.5, allow_nan=False)


@st.composite
def unit_vectors(draw) -> list[float]:
    v = np.array([draw(st.floats(-1, 1)) for _ in range(3)])
    if np.linalg.norm(v) < 0.1:
        v = np.array([0.0, 0.0, 1.0])
    return [float(x) for x in v / np.linalg.norm(v)]


@st.composite
def links(draw, i: int) -> dict:
    """A link whose inertia is a solid box's (positive definite, triangle inequality strict)."""
    mass = draw(st.floats(0.1, 10.0))
    a, b, c = (draw(st.floats(0.05, 0.6)) for _ in range(3))
    box = {
        "xx": mass * (b * b + c * c) / 12,
        "yy": mass * (a * a + c * c) / 12,
        "zz": mass * (a * a + b * b) / 12,
    }
    return {
        "name": f"link{i + 1}",
        "joint": {
            "origin": [draw(finite) for _ in range(3)],
            "rpy": [draw(st.floats(-math.pi, math.pi)) for _ in range(3)],
            "axis": draw(unit_vectors()),
        },
        "mass": mass,
        "com": [draw(finite) for _ in range(3)],
        "inertia": box,
    }


@st.composite
def arms(draw) -> dict:
    n = draw(st.integers(1, 2))
    return {
        "kind": "arm",
        "name": "random-arm",
        "gravity": draw(st.floats(0.0, 20.0)),
        "links": [draw(links(i)) for i in range(n)],
        "tool": {"link": f"link{n}", "point": [draw(finite) for _ in range(3)]},
    }


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=arms(), seed=st.integers(0, 2**31 - 1))
def test_random_valid_arms_derive_to_pinocchios_positive_definite_H(
    data: dict, seed: int, tmp_path: Path
) -> None:
    import pinocchio as pin
    from coopgen_derive.derive.system import derive_arm
    from pinocchio_twin import pinocchio_model

    path = tmp_path / "random-arm.toml"
    path.write_text(to_toml(data))
    desc = load_arm(path)
    assert [desc.numeric(link.mass) for link in desc.links] == [link["mass"] for link in data["links"]]
    sys_ = derive_arm(desc, lagrangian=True)
    H_of_q = sp.lambdify([sys_.q], sys_.linear.H(list(sys_.linear.nominal)), "numpy")
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, desc.n)
    H = np.asarray(H_of_q(q), dtype=float)
    assert np.all(np.isfinite(H))
    assert np.abs(H - H.T).max() <= 1e-12
    assert np.linalg.eigvalsh(H)[0] > 0
    model, pdata = pinocchio_model(path)
    H_pin = pin.crba(model, pdata, q)
    H_pin = np.triu(H_pin) + np.triu(H_pin, 1).T
    assert np.abs(H - H_pin).max() <= 1e-10 * max(1.0, np.abs(H_pin).max())


def _positions(node, trail=()) -> list[tuple]:
    """Every (container, key) of a TOML tree: the places a mutation can strike."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else []
    for key, value in items:
        out.append((node, key, trail + (key,)))
        out += _positions(value, trail + (key,))
    return out


JUNK = st.one_of(
    st.text(max_size=40),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 0, -1, 2**63 - 1, True]),
    st.floats(),
    st.integers(),
    st.lists(st.floats(), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
    st.sampled_from(["pi/0", "9**9**9", "__import__('os')", "m3*l2", "sqrt(-1)", "1e400", "lc3"]),
)


@st.composite
def mutations(draw, base: dict) -> dict:
    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        positions = _positions(data)
        container, key, _ = positions[draw(st.integers(0, len(positions) - 1))]
        kind = draw(st.sampled_from(["drop", "misspell", "replace"]))
        if kind == "drop":
            del container[key]
        elif kind == "misspell" and isinstance(container, dict):
            new_key = draw(st.sampled_from([key + "s", key.upper(), key[:-1] or "x", key[::-1], "_" + key]))
            container[new_key] = container.pop(key)
        else:
            container[key] = draw(JUNK)
    return data


def _assert_finite(desc: ArmDescription | CooperativeDescription) -> None:
    """Whatever parses holds finite numbers only."""
    values = [desc.gravity] + [x for v in desc.param_sets.values() for x in v]
    arms_ = [desc] if isinstance(desc, ArmDescription) else [a.desc for a in desc.arms]
    for arm in arms_:
        for link in arm.links:
            exprs = [link.mass, *link.com, *link.joint_origin, *link.inertia.values()]
            values += [arm.numeric(e) for e in exprs] + list(link.joint_rpy) + list(link.joint_axis)
        values += [arm.numeric(e) for e in arm.tool_point]
    values += [desc.numeric(e) for e in desc.parameterization.expressions or []]
    assert all(math.isfinite(v) for v in values), values


def _outcome(parse, data: dict, path: Path) -> None:
    try:
        desc = parse(data, path)
    except DescriptionError as exc:
        assert_one_line(str(exc), path)
    else:
        _assert_finite(desc)


ARM_DATA = {
    name: tomllib.loads((MODELS / f"{name}.toml").read_text()) for name in ("paper-arm", "general-3dof")
}


@settings(max_examples=300, deadline=None)
@given(data=st.one_of(mutations(ARM_DATA["paper-arm"]), mutations(ARM_DATA["general-3dof"])))
def test_mutated_arms_parse_or_raise_the_documented_error(data: dict) -> None:
    _outcome(parse_arm, data, MODELS / "mutated-arm.toml")


@pytest.fixture(scope="module")
def coop_folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("coop")
    (folder / "paper-arm.toml").write_text(ARM_TEXT)
    return folder


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=mutations(tomllib.loads(COOP_TEXT)))
def test_mutated_cooperative_descriptions_parse_or_raise_the_documented_error(
    data: dict, coop_folder
) -> None:
    _outcome(parse_cooperative, data, coop_folder / "coop.toml")


EXPRESSION_TEXT = st.one_of(
    st.text(max_size=60),
    st.text(alphabet="m3l2lc0.1+-*/()**pisqrt, ", max_size=40),
)


@settings(max_examples=200, deadline=None)
@given(text=EXPRESSION_TEXT, where=st.sampled_from(["mass", "com", "pi7"]))
def test_random_strings_as_expressions_parse_or_raise_the_documented_error(text: str, where: str) -> None:
    data = copy.deepcopy(ARM_DATA["paper-arm"])
    if where == "mass":
        data["links"][2]["mass"] = text
    elif where == "com":
        data["links"][2]["com"][0] = text
    else:
        data["parameters"]["expressions"]["pi7"] = text
    _outcome(parse_arm, data, MODELS / "random-expression.toml")


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode)))
def test_random_file_contents_raise_the_documented_error(content: bytes, tmp_path: Path) -> None:
    path = tmp_path / "random.toml"
    path.write_bytes(content)
    with pytest.raises(DescriptionError) as err:
        load_arm(path)
    assert_one_line(str(err.value), path)
