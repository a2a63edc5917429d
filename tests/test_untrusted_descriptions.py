"""A description file is untrusted input: it is parsed by a grammar, never evaluated.

(a) code-execution and injection attempts are rejected naming the field, and the marker file they
try to create never appears; (b) huge powers and deep nesting are rejected fast, in-process and
through `generate` in a subprocess with a timeout; (c) property-based: random valid arms parse and
derive to an H that is symmetric positive definite and equal to Pinocchio's, and random mutations
of the shipped descriptions either parse to finite numbers or raise DescriptionError naming the
file; (d) the table of bad inputs (description_error_cases.py) with the message each gets, and
docs/errors.md kept equal to it.
"""

from __future__ import annotations

import copy
import difflib
import json
import math
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from conftest import generation_env
from coopgen_derive.describe.arm import ArmDescription, load_arm, parse_arm
from coopgen_derive.describe.cooperative import CooperativeDescription, load_cooperative, parse_cooperative
from coopgen_derive.describe.fields import DescriptionError
from description_error_cases import CASES, DOCS, SECTION, message_of, rendered, section_of
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "derivation" / "models"
ARM_TEXT = (MODELS / "paper-arm.toml").read_text()
COOP_TEXT = (MODELS / "paper.toml").read_text()


def toml_string(text: str) -> str:
    """A TOML basic string holding ``text`` exactly (JSON escapes are TOML escapes for these)."""
    return json.dumps(text)


def assert_one_line(message: str, path: Path) -> None:
    assert message.startswith(f"{path}: "), message
    assert "\n" not in message and "Traceback" not in message, message


# --- (a) injection ----------------------------------------------------------------------------
def shapes(marker: Path) -> dict[str, str]:
    """Expressions that run code, or reach for it, when a parser evaluates them."""
    return {
        "import-system": f"__import__('os').system('touch {marker}')",
        "issue-payload": f"__import__('os').system('touch {marker}') * 0 + m3",
        "attribute-chain": "().__class__.__bases__[0].__subclasses__()",
        "lambda": f"(lambda: __import__('os').system('touch {marker}'))()",
        "comprehension": f"[open('{marker}', 'w') for x in (1,)]",
        "dunder-name": "__builtins__",
        "attribute-of-quantity": "m3.__class__",
        "open-call": f"open('{marker}', 'w')",
        "exec-call": f"exec(\"open('{marker}', 'w')\")",
        "subscript": "[m3][0]",
        "walrus": "(x := m3)",
        "statement": f"m3; import os; os.system('touch {marker}')",
        "newline": f"m3\nimport os; os.system('touch {marker}')",
        "f-string": "f'{m3}'",
        "keyword-call": "sqrt(x=m3)",
    }


ARM_FIELDS = {
    "parameters.expressions.pi7": 'pi7 = "m3*l2"',
    "links[2].mass": 'mass = "m3"',
    "links[2].com[0]": 'com = ["lc3", 0, 0]',
    "links[2].inertia.yy": 'inertia = { xx = 0, yy = "I3", zz = "I3" }',
    "tool.point[0]": 'point = ["l3", 0, 0]',
}


def _arm_with(field: str, expression: str) -> str:
    line = ARM_FIELDS[field]
    key, _, rest = line.partition(" = ")
    if field.endswith("[0]"):
        new = line.replace(rest.split(",")[0], "[" + toml_string(expression))
    elif ".inertia." in field:
        new = line.replace('yy = "I3"', f"yy = {toml_string(expression)}")
    else:
        new = f"{key} = {toml_string(expression)}"
    assert ARM_TEXT.count(line) == 1
    return ARM_TEXT.replace(line, new)


def test_the_payload_is_live_under_an_evaluating_parser(tmp_path: Path) -> None:
    """Control: sympy.parse_expr (what descriptions went through) runs the issue's payload, so a
    marker that stays absent below is the parser's doing, not a dud payload."""
    marker = tmp_path / "control-marker"
    sp.parse_expr(shapes(marker)["issue-payload"], local_dict={"m3": sp.Symbol("m3")})
    assert marker.exists()


@pytest.mark.parametrize("field", ARM_FIELDS)
@pytest.mark.parametrize("shape", list(shapes(Path("M"))))
def test_injection_in_an_arm_is_rejected(shape: str, field: str, tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    path = tmp_path / "arm.toml"
    expression = shapes(marker)[shape]
    path.write_text(_arm_with(field, expression))
    with pytest.raises(DescriptionError) as err:
        load_arm(path)
    message = str(err.value)
    assert_one_line(message, path)
    assert f"field '{field}' = " in message, message
    assert "not an expression" in message, message
    assert not marker.exists()


@pytest.mark.parametrize("shape", list(shapes(Path("M"))))
def test_injection_in_a_cooperative_rpy_is_rejected(shape: str, tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    (tmp_path / "paper-arm.toml").write_text(ARM_TEXT)
    path = tmp_path / "coop.toml"
    old = "base = { origin = [0, 0.25, 0], rpy = [0, 0, 0] }"
    new = f"base = {{ origin = [0, 0.25, 0], rpy = [0, 0, {toml_string(shapes(marker)[shape])}] }}"
    path.write_text(COOP_TEXT.replace(old, new))
    with pytest.raises(DescriptionError) as err:
        load_cooperative(path)
    message = str(err.value)
    assert_one_line(message, path)
    assert "field 'arms[1].base.rpy[2]' = " in message and "not an angle expression" in message, message
    assert not marker.exists()


BAD_NAMES = ["a*/b", "a\nb", 'a"b', "a'b", "../x", "/abs/x", "a b", "", "_x", "x.y", "a" * 65, "é"]
NAME_FIELDS = {
    # field: (line of paper-arm.toml, how the name replaces it)
    "name": ('name = "paper-arm"', "name = {}"),
    "parameters.names[7]": ('"pi8"]', "{}]"),
    "links[2].name": ('name = "q3"', "name = {}"),
    "param_sets.X": ("table4 = [", "{} = ["),
    "quantities.X": ("lc3 = 0.15", "{} = 0.15"),
}


@pytest.mark.parametrize("field", NAME_FIELDS)
@pytest.mark.parametrize("name", BAD_NAMES, ids=[repr(n)[:12] for n in BAD_NAMES])
def test_bad_names_are_rejected_before_anything_is_written(name: str, field: str, tmp_path: Path) -> None:
    line, pattern = NAME_FIELDS[field]
    path = tmp_path / "arm.toml"
    path.write_text(ARM_TEXT.replace(line, pattern.format(toml_string(name)), 1))
    with pytest.raises(DescriptionError) as err:
        load_arm(path)
    message = str(err.value)
    assert_one_line(message, path)
    shown = name if name.isprintable() else name.encode("unicode_escape").decode("ascii")
    expected = field.replace("X", shown) if field.endswith("X") else field
    assert f"field '{expected}' = " in message, message
    assert "not a valid name" in message or "names match" in message, message
    assert list(tmp_path.iterdir()) == [path]


@pytest.mark.parametrize("variant", ["payload", "escaping-name"])
def test_generate_rejects_without_running_or_writing_anything(variant: str, tmp_path: Path) -> None:
    """End to end: `generate` on a file with the issue's payload (or a system name that would leave
    its folder) exits 2 with one error line within the time limit, and writes nothing."""
    marker = tmp_path / "marker"
    path = tmp_path / "evil.toml"
    text = _arm_with("parameters.expressions.pi7", shapes(marker)["issue-payload"])
    if variant == "escaping-name":
        text = ARM_TEXT.replace('name = "paper-arm"', 'name = "../escape"')
    path.write_text(text)
    out = tmp_path / "out" / "generated"
    proc = subprocess.run(
        [sys.executable, "-m", "coopgen_derive.generate", "--out", str(out), str(path)],
        cwd=ROOT,
        env=generation_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    field = "name" if variant == "escaping-name" else "parameters.expressions.pi7"
    assert len(errors) == 1 and errors[0].startswith(f"error: {path}: field '{field}' = "), proc.stderr
    assert "Traceback" not in proc.stderr
    assert not marker.exists() and not out.exists() and not (tmp_path / "escape").exists()
    assert not out.parent.exists() or not any(out.parent.iterdir())


# --- (b) time bounds --------------------------------------------------------------------------
BOMBS = [
    "0*9**9**9**9",
    "9**9**9**9",
    "2**8**8",
    "(m1 + m2 + m3 + l2)**8**8",
    "((((((1.000000000001**8)**8)**8)**8)**8)**8)",
    "((((((m3**8)**8)**8)**8)**8)**8)",
    "(((((((((((((((((((((((((((((m3)))))))))))))))))))))))))))))" + "**1" * 28,
    "-" * 250 + "m3",
    "1e999",
    "1e-999**-8",
    "sin(" * 60 + "m3" + ")" * 60,
    "m3*" * 80 + "m3",
]


@pytest.mark.parametrize("bomb", BOMBS, ids=[b[:16] for b in BOMBS])
def test_expression_bombs_are_rejected_fast(bomb: str, tmp_path: Path) -> None:
    path = tmp_path / "arm.toml"
    path.write_text(_arm_with("parameters.expressions.pi7", bomb))
    t0 = time.perf_counter()
    with pytest.raises(DescriptionError) as err:
        load_arm(path)
    seconds = time.perf_counter() - t0
    assert "field 'parameters.expressions.pi7' = " in str(err.value), str(err.value)
    assert seconds < 1.0, f"{bomb!r} took {seconds:.2f} s to reject"


def test_redundant_parentheses_are_only_parentheses() -> None:
    """Parentheses make no tree nodes: 120 of them around m3 are m3 (and parse at once)."""
    data = copy.deepcopy(ARM_DATA["paper-arm"])
    data["parameters"]["expressions"]["pi7"] = "(" * 120 + "m3*l2" + ")" * 120
    t0 = time.perf_counter()
    desc = parse_arm(data, MODELS / "parentheses.toml")
    assert time.perf_counter() - t0 < 1.0
    m3, l2 = sp.symbols("m3 l2", real=True)
    assert desc.parameterization.expressions[6] == m3 * l2


def test_the_issues_hang_ends_in_a_subprocess_with_a_timeout(tmp_path: Path) -> None:
    """`0*9**9**9**9` made generation hang; now the load ends within the timeout with the error."""
    path = tmp_path / "arm.toml"
    path.write_text(_arm_with("parameters.expressions.pi7", "0*9**9**9**9 + m3*l2"))
    code = "import sys; from coopgen_derive.describe.arm import load_arm; load_arm(sys.argv[1])"
    proc = subprocess.run(
        [sys.executable, "-c", code, str(path)], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 1
    assert "DescriptionError" in proc.stderr and "exponent 9 not allowed" in proc.stderr, proc.stderr


# --- (c) property-based -----------------------------------------------------------------------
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
    sys_ = derive_arm(desc, "random-arm.toml")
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


# --- (d) the table of bad inputs and docs/errors.md -------------------------------------------
def test_the_table_has_enough_distinct_cases() -> None:
    assert len(CASES) >= 30
    assert len({c.id for c in CASES}) == len(CASES)
    assert len({(c.edits, c.raw, c.base) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_gets_its_message(case, tmp_path: Path) -> None:
    path, message = message_of(case, tmp_path)
    assert_one_line(message, path)
    if case.field is not None:
        assert message.startswith(f"{path}: field '{case.field}' "), message
    assert case.fragment in message, message


def test_docs_errors_md_is_the_table_of_the_cases(tmp_path: Path) -> None:
    assert DOCS.exists(), "docs/errors.md is missing: run python tests/description_error_cases.py"
    current = section_of(DOCS.read_text())
    assert current.startswith(SECTION)
    expected = rendered(tmp_path)
    if current != expected:
        diff = "\n".join(
            difflib.unified_diff(current.splitlines(), expected.splitlines(), "docs", "cases", lineterm="")
        )
        pytest.fail(
            f"docs/errors.md differs from the cases; run python tests/description_error_cases.py\n{diff}"
        )
