"""generated/ is exactly what `make generate` writes now; generation is deterministic; a failed
generation leaves its output folder as it was; the runtime never imports sympy."""

from __future__ import annotations

import difflib
import subprocess
import sys
import textwrap
from pathlib import Path

from conftest import GENERATED, MODELS, ROOT
from coopgen_derive.generate import main as generate_main

MAX_LINES_PER_FILE = 40
MAX_LINES = 400
MAX_WIDTH = 200  # a saved CasADi Function is one very long line


def _tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _as_text(data: bytes) -> str | None:
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _differences(expected: Path, actual: Path, labels: tuple[str, str]) -> list[str]:
    """What differs between two trees, readably: files only in one, a unified diff of each differing
    text file (cut short), the names of differing binary files."""
    a, b = _tree(expected), _tree(actual)
    out = [f"only in the {labels[0]} tree ({expected}): {name}" for name in sorted(set(a) - set(b))]
    out += [f"only in the {labels[1]} tree ({actual}): {name}" for name in sorted(set(b) - set(a))]
    for name in sorted(set(a) & set(b)):
        if a[name] == b[name]:
            continue
        ta, tb = _as_text(a[name]), _as_text(b[name])
        if ta is None or tb is None:
            out.append(f"binary file differs: {name}")
            continue
        diff = list(
            difflib.unified_diff(
                ta.splitlines(),
                tb.splitlines(),
                f"{labels[0]}/{name}",
                f"{labels[1]}/{name}",
                lineterm="",
            )
        )
        diff = [
            d if len(d) <= MAX_WIDTH else f"{d[:MAX_WIDTH]}... (+{len(d) - MAX_WIDTH} chars)" for d in diff
        ]
        if len(diff) > MAX_LINES_PER_FILE:
            diff = diff[:MAX_LINES_PER_FILE] + [f"... ({len(diff) - MAX_LINES_PER_FILE} more diff lines)"]
        out += diff
    if len(out) > MAX_LINES:
        out = out[:MAX_LINES] + [f"... ({len(out) - MAX_LINES} more lines)"]
    return out


def test_committed_generated_is_what_generation_writes(fresh_generation):
    problems = _differences(GENERATED, fresh_generation.first, ("committed", "fresh"))
    assert not problems, (
        "generated/ differs from a fresh generation of derivation/models/:\n"
        + "\n".join(problems)
        + "\n\nrun `make generate` and commit generated/"
    )


def test_generation_is_deterministic(fresh_generation):
    assert (fresh_generation.first / "index.json").is_file()
    problems = _differences(fresh_generation.first, fresh_generation.second, ("first", "second"))
    assert not problems, "two generations of the same descriptions differ:\n" + "\n".join(problems)


def test_failed_generation_leaves_the_output_untouched(tmp_path, capsys):
    out = tmp_path / "generated"
    # An existing output: a copy of the committed tree.
    for name, data in _tree(GENERATED).items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(data)
    before = _tree(out)
    # Sorted after planar-2link, so one system is already staged when this one fails.
    bad = tmp_path / "zz-bad.toml"
    text = (MODELS / "paper-arm.toml").read_text()
    assert text.count('mass = "m3"') == 1
    bad.write_text(
        text.replace('name = "paper-arm"', 'name = "bad-arm"').replace('mass = "m3"', "mass = -1.0")
    )

    code = generate_main(["--out", str(out), str(MODELS / "planar-2link.toml"), str(bad)])

    assert code == 2
    err = capsys.readouterr().err
    assert "links[2].mass" in err and str(bad) in err and "unchanged" in err
    assert _tree(out) == before
    # No staging folder is left behind next to the output.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["generated", "zz-bad.toml"]


def test_runtime_imports_no_sympy():
    script = textwrap.dedent(
        """
        import importlib, pkgutil, sys
        import coopgen
        model = coopgen.load_model("paper-arm")
        H = model.H([0.1, 0.2, 0.3])
        assert H.shape == (3, 3) and H[0, 0] > 0
        # Every runtime module, not only the ones load_model needs (__main__ would run the CLI).
        for info in pkgutil.walk_packages(coopgen.__path__, "coopgen."):
            if not info.name.endswith("__main__"):
                importlib.import_module(info.name)
        print(sorted(m for m in sys.modules if m == "sympy" or m.startswith("sympy.")))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]", f"coopgen imported sympy: {done.stdout}"
