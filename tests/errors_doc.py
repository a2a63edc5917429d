"""docs/errors.md: one table per kind of bad input, each rendered from its case table with the
message each case gets now. Sections: "Description files" (description_error_cases.CASES),
"Runtime API" (runtime_error_cases), "Command line" (cli_error_cases), "C cache" (cache_cases).
``python tests/errors_doc.py`` rewrites every section; a test per section fails with a diff when it
differs from its cases.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

from description_error_cases import CASES, ROOT, Case, message_of

DOCS = ROOT / "docs" / "errors.md"
SECTION = "## Description files"
RUNTIME = "## Runtime API"
COMMAND_LINE = "## Command line"
CACHE = "## C cache"


def _cell(text: str) -> str:
    return "`" + text.replace("\n", "\\n").replace("|", "\\|") + "`"


def _change(case: Case) -> str:
    if case.base == "bytes":
        shown = case.raw if len(case.raw) <= 40 else case.raw[:20] + b"..." + case.raw[-10:]
        return f"file bytes {_cell(repr(shown))}"
    if case.base in ("missing", "directory"):
        return {"missing": "a path that does not exist", "directory": "a directory"}[case.base]
    edits = "; ".join(_cell(new.strip() or "(deleted)") for _, new in case.edits)
    return f"{case.base}.toml with {edits}"


def table(messages: dict[str, str]) -> str:
    """The Markdown section: one row per case, the file's path written FILE."""
    lines = [
        SECTION,
        "",
        "Every error reading a description is one line, `FILE: field 'X' = VALUE: why` (or `FILE: why` for",
        "the file itself). Each row is a case of `tests/test_untrusted_descriptions.py`; this section is",
        "written by `python tests/errors_doc.py` and a test keeps it equal to the cases.",
        "",
        "| case | input | message |",
        "| --- | --- | --- |",
    ]
    for case in CASES:
        lines.append(f"| {case.id} | {_change(case)} | {_cell(messages[case.id])} |")
    return "\n".join(lines) + "\n"


def rendered(folder: Path) -> str:
    """The section as the cases give it now (each case written in its own subfolder)."""
    messages = {}
    for case in CASES:
        sub = folder / case.id
        sub.mkdir()
        path, message = message_of(case, sub)
        messages[case.id] = message.replace(str(path), "FILE")
    return table(messages)


def runtime_section() -> str:
    """The "Runtime API" section: each case's expression and the message it gets (the same on
    both backends, which tests/test_runtime_errors.py checks)."""
    from runtime_error_cases import CASES as RUNTIME_CASES
    from runtime_error_cases import outcome, shown

    import coopgen

    lines = [
        RUNTIME,
        "",
        "A bad argument is an `InputError`, a valid one without an answer an `EvaluationError` (both",
        "`ValueError`; `TrajectoryError` is an `InputError`); the message names the function and the",
        "argument, and it is the same on the CasADi and the C backend. `m` is the loaded model, `q` a",
        "configuration inside its workspace, `qd` a small rate, `ctrl` the paper's adaptive controller,",
        "`line` a short line near the tool; `SHIPPED` is the folder of the shipped systems. Each row is",
        "a case of `tests/test_runtime_errors.py`, run on both backends.",
        "",
        "| case | system | call | error | message |",
        "| --- | --- | --- | --- | --- |",
    ]
    models: dict[str, coopgen.Model] = {}
    for case in RUNTIME_CASES:
        model = models.setdefault(case.system, coopgen.load_model(case.system))
        exc = outcome(case, model)
        error, message = type(exc).__name__, _cell(shown(str(exc)))
        lines.append(f"| {case.id} | {case.system} | {_cell(case.call)} | {error} | {message} |")
    return "\n".join(lines) + "\n"


def command_line_section(folder: Path) -> str:
    """The "Command line" section: each argv, its exit status and the one line it prints."""
    from cli_error_cases import CASES as CLI_CASES
    from cli_error_cases import make_folder, run_case
    from runtime_error_cases import shown

    lines = [
        COMMAND_LINE,
        "",
        "Every command that cannot finish prints one line on stderr: exit status 2 for a user error (a",
        "bad value, a refused input, a file or folder that cannot be read or written, checked before any",
        "work), 1 for an internal error (the line names the file the traceback was written to, and a run",
        "with `--out` keeps its log so far). `TMP` is a folder holding `a-file` and `read-only/`. Each",
        "row is a case of `tests/test_cli_errors.py`.",
        "",
        "| case | command | exit | message |",
        "| --- | --- | --- | --- |",
    ]
    for case in CLI_CASES:
        base = folder / f"cli-{case.id}"
        base.mkdir()
        make_folder(base)
        code, text = run_case(case, base)
        command = "coopgen " + " ".join(a.replace(str(ROOT), "ROOT") for a in case.argv)
        lines.append(f"| {case.id} | {_cell(command)} | {code} | {_cell(shown(text.strip()))} |")
    return "\n".join(lines) + "\n"


def cache_section(folder: Path) -> str:
    """The "C cache" section: each attack or mistake and what the build does."""
    from cache_cases import CASES as CACHE_CASES
    from cache_cases import run_case

    lines = [
        CACHE,
        "",
        "The C backend's libraries live in `$COOPGEN_CACHE` (else `$XDG_CACHE_HOME/coopgen`, else",
        "`~/.cache/coopgen`) as `<key>/lib<name>.so` with `lib<name>.so.sha256` beside it; `<key>` hashes",
        "the source, the header, the compile command and the compiler's `--version`. Folders are created",
        "0700; a library is loaded only when its SHA-256 is the recorded one. Each row is a case of",
        "`tests/test_c_cache.py` (`TMP` is the case's folder).",
        "",
        "| case | what is done to the cache | outcome |",
        "| --- | --- | --- |",
    ]
    for case in CACHE_CASES:
        base = folder / f"cache-{case.id}"
        base.mkdir()
        if case.needs_root and hasattr(os, "geteuid") and os.geteuid() != 0:
            raise SystemExit(f"{case.id}: the C cache section needs root (chown); run as root")
        _, _, message = run_case(case, base)
        lines.append(f"| {case.id} | {case.setup} | {_cell(_short_key(message))} |")
    return "\n".join(lines) + "\n"


def _short_key(message: str) -> str:
    """A library folder's hash as KEY (it depends on the case's paths)."""
    import re

    return re.sub(r"/[0-9a-f]{24}\b", "/KEY", message)


SECTIONS: dict[str, Callable[[Path], str]] = {
    SECTION: rendered,
    RUNTIME: lambda folder: runtime_section(),
    COMMAND_LINE: command_line_section,
    CACHE: cache_section,
}


def section_of(text: str, title: str = SECTION) -> str:
    """The section ``title`` of docs/errors.md ('' when absent)."""
    start = text.find(title + "\n")
    if start < 0:
        return ""
    end = text.find("\n## ", start + len(title))
    return text[start : end if end >= 0 else len(text)].rstrip("\n") + "\n"


def write_docs(folder: Path) -> None:
    text = DOCS.read_text() if DOCS.exists() else "# Errors\n\n"
    for title, render in SECTIONS.items():
        old = section_of(text, title)
        sub = folder / title.strip("# ").replace(" ", "-")
        sub.mkdir()
        new = render(sub)
        text = text.replace(old, new) if old else text.rstrip("\n") + "\n\n" + new
    DOCS.parent.mkdir(exist_ok=True)
    DOCS.write_text(text)


if __name__ == "__main__":
    import tempfile

    sys.path.insert(0, str(ROOT))  # coopgen_derive from this checkout
    with tempfile.TemporaryDirectory() as tmp:
        write_docs(Path(tmp))
    print(f"wrote {DOCS.relative_to(ROOT)}")
