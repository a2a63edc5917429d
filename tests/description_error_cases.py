"""Bad description inputs and the one-line message each gets: the cases of
tests/test_untrusted_descriptions.py and the table "Description files" of docs/errors.md.

``python tests/errors_doc.py`` rewrites that section of docs/errors.md from the cases (a test fails
with a diff when the two differ).

A case edits a copy of a shipped description (``paper-arm.toml``, or the cooperative ``paper.toml``
next to a copy of its arm), or writes raw bytes, and names the field the message must name (None
for errors of the file itself) and a fragment the message must contain.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "derivation" / "models"

LINK3_JOINT = 'joint = { origin = ["l2", 0, 0], axis = [0, -1, 0] }'
LINK3_INERTIA = 'inertia = { xx = 0, yy = "I3", zz = "I3" }'
INJECT = "__import__('os').system('touch MARKER')"


@dataclass(frozen=True)
class Case:
    id: str
    base: str  # "paper-arm", "paper" (cooperative), "bytes" (raw content), "missing", "directory"
    edits: tuple[tuple[str, str], ...]  # (text of the base, its replacement)
    field: str | None  # the field the message names; None for an error of the file itself
    fragment: str  # the message must contain it
    raw: bytes = b""  # the file's content when base == "bytes"


def arm(id: str, old: str, new: str, field: str, fragment: str) -> Case:
    return Case(id, "paper-arm", ((old, new),), field, fragment)


def coop(id: str, old: str, new: str, field: str, fragment: str) -> Case:
    return Case(id, "paper", ((old, new),), field, fragment)


def raw(id: str, content: bytes, fragment: str) -> Case:
    return Case(id, "bytes", (), None, fragment, content)


CASES: list[Case] = [
    # the schema is closed
    arm("unknown-top-key", "gravity = 9.81", "gravty = 9.81", "gravty", "did you mean 'gravity'?"),
    arm(
        "misspelt-joint-rpy",
        LINK3_JOINT,
        LINK3_JOINT.replace("axis", "rpY = [0, 0, 1], axis"),
        "links[2].joint.rpY",
        "did you mean 'rpy'?",
    ),
    arm("misspelt-mass", 'mass = "m3"', 'masss = "m3"', "links[2].masss", "did you mean 'mass'?"),
    arm(
        "unknown-inertia-key",
        LINK3_INERTIA,
        LINK3_INERTIA.replace("xx", "xxx"),
        "links[2].inertia.xxx",
        "did you mean 'xx'?",
    ),
    arm(
        "misspelt-parameter",
        'pi7 = "m3*l2"',
        'pi77 = "m3*l2"',
        "parameters.expressions.pi77",
        "did you mean 'pi7'?",
    ),
    arm(
        "unknown-limit-key",
        LINK3_JOINT,
        LINK3_JOINT.replace("axis", "limits = { max = 1 }, axis"),
        "links[2].joint.limits.max",
        "unknown key",
    ),
    arm("missing-mass", 'mass = "m3"\n', "", "links[2].mass", "is missing"),
    # masses and ranges
    arm("negative-mass", 'mass = "m3"', "mass = -1.5", "links[2].mass", "mass must be >= 0"),
    arm("huge-mass", 'mass = "m3"', "mass = 1e6", "links[2].mass", "expected mass <= 100000 kg"),
    Case(
        "all-masses-zero",
        "paper-arm",
        (("m1 = 5.0 ", "m1 = 0.0 "), ("m2 = 3.0 ", "m2 = 0.0 "), ("m3 = 1.0 ", "m3 = 0.0 ")),
        "links[].mass",
        "at least one moving body must have mass > 0",
    ),
    Case(
        "empty-last-link",
        "paper-arm",
        (('mass = "m3"', "mass = 0"), (LINK3_INERTIA, "inertia = { xx = 0, yy = 0, zz = 0 }")),
        "links[2].mass",
        "moves no mass and no inertia",
    ),
    arm("gravity-inf", "gravity = 9.81", "gravity = inf", "gravity", "a number >= 0 and <= 100"),
    arm("gravity-negative", "gravity = 9.81", "gravity = -9.81", "gravity", ">= 0"),
    arm("gravity-string", "gravity = 9.81", 'gravity = "9.81"', "gravity", "a number >= 0"),
    arm("quantity-1e300", "l2 = 0.4 ", "l2 = 1e300 ", "quantities.l2", "expected |value| <= 1e+06"),
    arm("quantity-nan", "l2 = 0.4 ", "l2 = nan ", "quantities.l2", "expected a finite number"),
    arm(
        "origin-too-far",
        LINK3_JOINT,
        LINK3_JOINT.replace('"l2"', "1000"),
        "links[2].joint.origin[0]",
        "expected |value| <= 100 m",
    ),
    arm(
        "com-by-expression-too-far",
        'com = ["lc3", 0, 0]',
        'com = ["lc3*1e4", 0, 0]',
        "links[2].com[0]",
        "evaluates to 1500",
    ),
    arm(
        "inertia-huge",
        LINK3_INERTIA,
        LINK3_INERTIA.replace('yy = "I3"', "yy = 1e6"),
        "links[2].inertia.yy",
        "expected |value| <= 100000 kg m^2",
    ),
    arm(
        "inertia-negative-moment",
        LINK3_INERTIA,
        LINK3_INERTIA.replace("xx = 0", "xx = -0.5"),
        "links[2].inertia",
        "not positive semi-definite",
    ),
    arm(
        "zero-axis",
        LINK3_JOINT,
        LINK3_JOINT.replace("[0, -1, 0]", "[0, 0, 0]"),
        "links[2].joint.axis",
        "must not be zero",
    ),
    arm(
        "rpy-in-degrees",
        LINK3_JOINT,
        LINK3_JOINT.replace("axis", "rpy = [0, 0, 90], axis"),
        "links[2].joint.rpy",
        "|angle| <= 12.5664 rad",
    ),
    arm(
        "joint-type",
        LINK3_JOINT,
        LINK3_JOINT.replace("axis", 'type = "helical", axis'),
        "links[2].joint.type",
        "expected one of ['revolute', 'prismatic']",
    ),
    arm(
        "limits-lower-above-upper",
        LINK3_JOINT,
        LINK3_JOINT.replace("axis", "limits = { lower = 1, upper = -1 }, axis"),
        "links[2].joint.limits",
        "lower 1 is above upper -1",
    ),
    arm(
        "limits-velocity-zero",
        LINK3_JOINT,
        LINK3_JOINT.replace("axis", "limits = { velocity = 0 }, axis"),
        "links[2].joint.limits.velocity",
        "expected 0 < velocity",
    ),
    arm(
        "tool-rpy",
        'point = ["l3", 0, 0]',
        'point = ["l3", 0, 0]\nrpy = [0, "pi"]',
        "tool.rpy",
        "expected 3 finite numbers",
    ),
    arm("ik-sign", "branch_sign = -1", "branch_sign = 2", "ik.branch_sign", "expected -1 or 1"),
    # expressions by the grammar
    arm(
        "inject-import",
        'pi7 = "m3*l2"',
        f'pi7 = "{INJECT}"',
        "parameters.expressions.pi7",
        "calls of \"__import__('os').system\" not allowed",
    ),
    arm(
        "inject-attributes",
        'mass = "m3"',
        'mass = "().__class__.__bases__[0].__subclasses__()"',
        "links[2].mass",
        "not allowed (functions: sqrt, sin, cos, tan, atan2)",
    ),
    arm(
        "inject-lambda",
        'com = ["lc3", 0, 0]',
        'com = ["lambda: 0", 0, 0]',
        "links[2].com[0]",
        "lambdas not allowed",
    ),
    arm(
        "inject-comprehension",
        'pi8 = "m3*lc3"',
        'pi8 = "[x for x in ()]"',
        "parameters.expressions.pi8",
        "comprehensions not allowed",
    ),
    arm(
        "inject-dunder",
        'pi8 = "m3*lc3"',
        'pi8 = "__builtins__"',
        "parameters.expressions.pi8",
        "'__builtins__' is not a quantity name",
    ),
    arm(
        "huge-power",
        'pi8 = "m3*lc3"',
        'pi8 = "0*9**9**9**9"',
        "parameters.expressions.pi8",
        "exponent 9 not allowed",
    ),
    arm(
        "symbolic-exponent",
        'pi8 = "m3*lc3"',
        'pi8 = "m3**lc3"',
        "parameters.expressions.pi8",
        "exponent lc3 not allowed",
    ),
    arm(
        "expansion-too-large",
        'pi8 = "m3*lc3"',
        'pi8 = "(m1 + m2 + m3)**8"',
        "parameters.expressions.pi8",
        "45 terms multiplied out, more than 32",
    ),
    arm(
        "deep-nesting",
        'pi8 = "m3*lc3"',
        'pi8 = "' + "(" * 30 + "m3" + ")**1" * 30 + '"',
        "parameters.expressions.pi8",
        "nested deeper than 24",
    ),
    arm(
        "division-by-zero",
        'pi8 = "m3*lc3"',
        'pi8 = "m3/(l2 - l2)"',
        "parameters.expressions.pi8",
        "division by zero",
    ),
    arm(
        "sqrt-negative",
        'pi8 = "m3*lc3"',
        'pi8 = "sqrt(-m3)"',
        "parameters.expressions.pi8",
        "square root of a negative value",
    ),
    arm(
        "unknown-quantity",
        'com = ["lc3", 0, 0]',
        'com = ["lc9", 0, 0]',
        "links[2].com[0]",
        "unknown quantity lc9",
    ),
    arm("syntax-error", 'mass = "m3"', 'mass = "m3 *"', "links[2].mass", "not an expression: invalid syntax"),
    arm("non-ascii", 'mass = "m3"', 'mass = "m3\u00b2"', "links[2].mass", "printable ASCII only"),
    arm(
        "too-long",
        'pi8 = "m3*lc3"',
        'pi8 = "' + "m3 + " * 60 + 'm3"',
        "parameters.expressions.pi8",
        "longer than 256 characters",
    ),
    # names
    arm("system-name-dotdot", 'name = "paper-arm"', 'name = "../x"', "name", "not a valid name"),
    arm("system-name-absolute", 'name = "paper-arm"', 'name = "/abs/x"', "name", "not a valid name"),
    arm("system-name-comment", 'name = "paper-arm"', 'name = "a*/b"', "name", "not a valid name"),
    arm("system-name-upper-case", 'name = "paper-arm"', 'name = "Paper"', "name", "[a-z][a-z0-9_-]{0,63}"),
    arm("parameter-name-newline", '"pi8"]', '"pi\\n8"]', "parameters.names[7]", "not a valid name"),
    arm("parameter-name-quote", '"pi8"]', '"pi8\\""]', "parameters.names[7]", "not a valid name"),
    arm("quantity-reserved-joint", "m1 = 5.0 ", "q1 = 5.0 ", "quantities.q1", "the derivation uses it"),
    arm("quantity-reserved-function", "Id = 0.03", "sin = 0.03", "quantities.sin", "the name is reserved"),
    arm("link-name-space", 'name = "q3"', 'name = "q 3"', "links[2].name", "not a valid name"),
    arm("param-set-nominal", "table2 = [", "nominal = [", "param_sets.nominal", "cannot be given"),
    arm("param-set-inf", "table4 = [0.01,", "table4 = [inf,", "param_sets.table4", "finite numbers"),
    arm(
        "title-newline",
        'title = "One 3-DoF revolute arm',
        'title = "One\\n3-DoF revolute arm',
        "title",
        "one line of printable text",
    ),
    arm("kind-mismatch", 'kind = "arm"', 'kind = "robot"', "kind", "expected 'arm'"),
    # cooperative descriptions
    coop(
        "coop-rpy-injection",
        'rpy = [0, 0, 0] }\n\n[[arms]]\nname = "b"',
        f'rpy = [0, 0, "{INJECT}"] }}\n\n[[arms]]\nname = "b"',
        "arms[0].base.rpy[2]",
        "not an angle expression",
    ),
    coop(
        "coop-rpy-division-by-zero",
        'rpy = [0, 0, 0] }\n\n[[arms]]\nname = "b"',
        'rpy = [0, 0, "pi/0"] }\n\n[[arms]]\nname = "b"',
        "arms[0].base.rpy[2]",
        "division by zero",
    ),
    coop(
        "coop-arm-file-parent",
        'description = "paper-arm.toml"\nbase = { origin = [0, -0.25',
        'description = "../paper-arm.toml"\nbase = { origin = [0, -0.25',
        "arms[0].description",
        "no '..'",
    ),
    coop(
        "coop-arm-file-absolute",
        'description = "paper-arm.toml"\nbase = { origin = [0, -0.25',
        'description = "/etc/passwd"\nbase = { origin = [0, -0.25',
        "arms[0].description",
        "relative path",
    ),
    coop("coop-object-mass-zero", 'mass = "m_o"', "mass = 0", "object.mass", "mass must be > 0"),
    coop("coop-friction-huge", "mu = 0.15", "mu = 100", "friction.mu", "expected a friction coefficient > 0"),
    coop(
        "coop-misspelt-grasp-type",
        'arm = "b"\ntype = "point"',
        'arm = "b"\ntpye = "point"',
        "grasps[1].tpye",
        "did you mean 'type'?",
    ),
    coop("coop-system-name", 'name = "paper"', 'name = "x\\ny"', "name", "not a valid name"),
    # the file itself
    raw("binary", b"\x00\x01\x02kind = 'arm'", "binary file (it contains NUL bytes)"),
    raw("not-utf8", b"kind = 'arm'\nname = '\xff\xfe'\n", "not UTF-8 text (byte 21, line 2)"),
    raw(
        "invalid-toml", b"kind = 'arm'\nname = = 'x'\n", "not valid TOML: Invalid value (at line 2, column 8)"
    ),
    raw(
        "duplicate-key", b"kind = 'arm'\nname = 'a'\nname = 'b'\n", "not valid TOML: Cannot overwrite a value"
    ),
    raw("nested-too-deeply", b"x = " + b"[" * 100000 + b"]" * 100000 + b"\n", "nested too deeply"),
    Case("missing-file", "missing", (), None, "no such file"),
    Case("directory", "directory", (), None, "is a directory"),
]


def write_case(case: Case, folder: Path) -> Path:
    """The case's description file in ``folder`` (for "missing", a path that does not exist)."""
    path = folder / ("coop.toml" if case.base == "paper" else "edited-arm.toml")
    if case.base == "missing":
        return path
    if case.base == "directory":
        path.mkdir()
        return path
    if case.base == "bytes":
        path.write_bytes(case.raw)
        return path
    if case.base == "paper":
        shutil.copy(MODELS / "paper-arm.toml", folder / "paper-arm.toml")
    text = (MODELS / f"{case.base}.toml").read_text()
    for old, new in case.edits:
        assert text.count(old) == 1, f"{case.id}: the base must contain {old!r} exactly once"
        text = text.replace(old, new)
    path.write_text(text)
    return path


def message_of(case: Case, folder: Path) -> tuple[Path, str]:
    """(the file, the DescriptionError message) of a case; an accepted case is an AssertionError."""
    from coopgen_derive.describe.arm import load_arm
    from coopgen_derive.describe.cooperative import load_cooperative
    from coopgen_derive.describe.fields import DescriptionError

    path = write_case(case, folder)
    load = load_cooperative if case.base == "paper" else load_arm
    try:
        load(path)
    except DescriptionError as exc:
        return path, str(exc)
    raise AssertionError(f"{case.id}: accepted")


def toml_string(text: str) -> str:
    """A TOML basic string holding ``text`` exactly (JSON escapes are TOML escapes for these)."""
    return json.dumps(text)


def assert_one_line(message: str, path: Path) -> None:
    """The documented form: the file first, then one line, never a traceback."""
    assert message.startswith(f"{path}: "), message
    assert "\n" not in message and "Traceback" not in message, message
