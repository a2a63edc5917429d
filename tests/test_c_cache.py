"""The C library cache cannot be poisoned or wedged: (a) each case of cache_cases.py (truncated,
planted and symlinked libraries are rebuilt and never loaded; folders of other users or writable
by others are refused in one line; a changed compiler builds anew; a failing compiler leaves no
temporary files) and docs/errors.md's "C cache" table; (b) the same through coopgen.load_model on a
real system; (c) new folders are 0700 whatever the umask.
"""

from __future__ import annotations

import difflib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cache_cases import CASES, answer_of, mode_of, planted_library, run_case, world
from errors_doc import CACHE, DOCS, cache_section, section_of

import coopgen
from coopgen.backends import c_library

ROOT_ONLY = pytest.mark.skipif(os.geteuid() != 0, reason="chown to another uid needs root")


@pytest.mark.parametrize(
    "case",
    [pytest.param(c, marks=ROOT_ONLY) if c.needs_root else c for c in CASES],
    ids=[c.id for c in CASES],
)
def test_cache_case(case, tmp_path: Path) -> None:
    outcome, cache, message = run_case(case, tmp_path)
    assert outcome == case.expect
    assert "\n" not in message
    if outcome == "refused":
        assert case.fragment in message, message
        for folder in [p for p in cache.root.rglob("*") if p.is_dir()] if cache.root.is_dir() else []:
            leftovers = [p.name for p in folder.iterdir() if p.name.startswith(".")]
            assert not leftovers, f"temporary files left in {folder}: {leftovers}"
        return
    lib = cache.build()
    assert answer_of(lib) == 42.0  # the real library: the planted one answers -1
    assert not cache.marker.exists(), "a planted library was loaded"
    folder = lib.parent
    assert sorted(p.name for p in folder.iterdir()) == [lib.name, lib.name + c_library.HASH_SUFFIX]
    if case.id == "compiler-changed":
        assert len([p for p in cache.root.iterdir() if p.is_dir()]) == 2


def test_the_planted_library_would_run_its_constructor(tmp_path: Path) -> None:
    """The planted cases can fail: loading the planted library writes the marker."""
    with world(tmp_path) as cache:
        planted = planted_library(cache)
        assert answer_of(planted) == -1.0
        assert cache.marker.read_text() == "ran"


def test_docs_errors_md_has_the_cache_table(tmp_path: Path) -> None:
    if os.geteuid() != 0:
        pytest.skip("the table's foreign-owner rows need root")
    current = section_of(DOCS.read_text(), CACHE)
    expected = cache_section(tmp_path)
    if current != expected:  # python tests/errors_doc.py rewrites it
        diff = "\n".join(difflib.unified_diff(current.splitlines(), expected.splitlines(), lineterm=""))
        pytest.fail(f"docs/errors.md differs from cache_cases.py; run python tests/errors_doc.py\n{diff}")


# --- (b) a real system ---------------------------------------------------------------------------------
LOAD = (
    "import coopgen, numpy as np, sys\n"
    "m = coopgen.load_model('paper-arm', backend='c')\n"
    "q = [0.3, -0.5, 0.7]\n"
    "ref = coopgen.load_model('paper-arm').H(q)\n"
    "assert np.max(np.abs(m.H(q) - ref)) <= 1e-12, (m.H(q), ref)\n"
    "print(m.backend.library_path)\n"
)


def _load_in_child(cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, COOPGEN_CACHE=str(cache))
    return subprocess.run(
        [sys.executable, "-c", LOAD],
        capture_output=True,
        text=True,
        env=env,
        cwd=Path(__file__).parent.parent,
    )


def _paper_arm_sources() -> tuple[Path, Path]:
    m = coopgen.load_model("paper-arm")
    return m.folder / m.info.c.source, m.folder / m.info.c.header


def test_a_truncated_library_of_a_system_is_rebuilt_not_loaded(tmp_path: Path, monkeypatch) -> None:
    """Formerly SIGBUS: the library is built here but only ever loaded by child processes."""
    monkeypatch.setenv("COOPGEN_CACHE", str(tmp_path / "cache"))
    lib = c_library.build_library(*_paper_arm_sources())
    good = lib.read_bytes()
    with open(lib, "r+b") as fh:
        fh.truncate(len(good) // 3)
    run = _load_in_child(tmp_path / "cache")
    assert run.returncode == 0, run.stderr
    assert Path(run.stdout.strip()) == lib and lib.read_bytes() == good


def test_a_planted_library_of_a_system_never_runs(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("COOPGEN_CACHE", str(tmp_path / "cache"))
    source, header = _paper_arm_sources()
    lib = c_library.build_library(source, header)
    marker = tmp_path / "MARKER"
    planted_c = tmp_path / "planted.c"  # the real functions, and a constructor
    constructor = (
        f'__attribute__((constructor)) static void planted(void) {{ fclose(fopen("{marker}", "w")); }}'
    )
    planted_c.write_text(source.read_text() + f"\n#include <stdio.h>\n{constructor}\n")
    planted = tmp_path / "planted.so"
    flags = [*c_library.CFLAGS, "-I", str(header.parent)]
    subprocess.run([c_library.find_compiler(), *flags, "-o", str(planted), str(planted_c), "-lm"], check=True)
    shutil.copyfile(planted, lib)
    run = _load_in_child(tmp_path / "cache")
    assert run.returncode == 0, run.stderr
    assert not marker.exists(), "the planted library was loaded"
    assert c_library.verified(lib) and lib.read_bytes() != planted.read_bytes()
    # The same load from a cache that holds the planted library with a matching record would run
    # it: the record is what stands between the cache and the loader (its folder is 0700).
    subprocess.run([sys.executable, "-c", f"import ctypes; ctypes.CDLL({str(planted)!r})"], check=True)
    assert marker.exists()


# --- (c) modes -------------------------------------------------------------------------------------------
def test_new_cache_folders_are_private_whatever_the_umask(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("COOPGEN_CACHE", str(tmp_path / "a" / "cache"))
    old = os.umask(0)
    try:
        lib = c_library.build_library(*_paper_arm_sources())
    finally:
        os.umask(old)
    assert mode_of(tmp_path / "a" / "cache") == 0o700 and mode_of(lib.parent) == 0o700
    assert mode_of(lib) & 0o022 == 0
    model = coopgen.load_model("paper-arm", backend="c")
    assert model.backend.library_path == lib
    q = np.array([0.1, 0.2, 0.3])
    assert np.allclose(model.H(q), coopgen.load_model("paper-arm").H(q), rtol=1e-12, atol=0)
