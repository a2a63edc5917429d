"""A description file is untrusted input: it is parsed by a grammar, never evaluated.

(a) code-execution and injection attempts are rejected naming the field, and the marker file they
try to create never appears; (b) huge powers and deep nesting are rejected fast, in-process and
through `generate` in a subprocess with a timeout; (c) the property-based part is in
test_untrusted_descriptions_properties.py; (d) the table of bad inputs (description_error_cases.py)
with the message each gets, and docs/errors.md kept equal to it.
"""

from __future__ import annotations

import difflib
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
import sympy as sp
from conftest import generation_env
from coopgen_derive.describe.arm import load_arm, parse_arm
from coopgen_derive.describe.cooperative import load_cooperative
from coopgen_derive.describe.fields import DescriptionError
from description_error_cases import CASES, assert_one_line, message_of, toml_string
from errors_doc import DOCS, SECTION, rendered, section_of

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "derivation" / "models"
ARM_TEXT = (MODELS / "paper-arm.toml").read_text()
COOP_TEXT = (MODELS / "paper.toml").read_text()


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
    data = tomllib.loads(ARM_TEXT)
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
    assert DOCS.exists(), "docs/errors.md is missing: run python tests/errors_doc.py"
    current = section_of(DOCS.read_text())
    assert current.startswith(SECTION)
    expected = rendered(tmp_path)
    if current != expected:  # python tests/errors_doc.py rewrites it
        diff = "\n".join(
            difflib.unified_diff(current.splitlines(), expected.splitlines(), "docs", "cases", lineterm="")
        )
        pytest.fail(f"docs/errors.md differs from the cases; run python tests/errors_doc.py\n{diff}")
