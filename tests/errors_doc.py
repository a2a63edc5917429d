"""docs/errors.md, section "Description files": the table of description_error_cases.CASES with
the message each case gets. ``python tests/errors_doc.py`` rewrites the section;
tests/test_untrusted_descriptions.py fails with a diff when it differs from the cases.
"""

from __future__ import annotations

import sys
from pathlib import Path

from description_error_cases import CASES, ROOT, Case, message_of

DOCS = ROOT / "docs" / "errors.md"
SECTION = "## Description files"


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


def section_of(text: str) -> str:
    """The "Description files" section of docs/errors.md ('' when absent)."""
    start = text.find(SECTION)
    if start < 0:
        return ""
    end = text.find("\n## ", start + len(SECTION))
    return text[start : end + 1 if end >= 0 else len(text)]


def write_docs(folder: Path) -> None:
    current = DOCS.read_text() if DOCS.exists() else "# Errors\n\n"
    old = section_of(current)
    new = rendered(folder)
    text = current.replace(old, new) if old else current.rstrip("\n") + "\n\n" + new
    DOCS.parent.mkdir(exist_ok=True)
    DOCS.write_text(text)


if __name__ == "__main__":
    import tempfile

    sys.path.insert(0, str(ROOT))  # coopgen_derive from this checkout
    with tempfile.TemporaryDirectory() as tmp:
        write_docs(Path(tmp))
    print(f"wrote {DOCS.relative_to(ROOT)}")
