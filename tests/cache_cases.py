"""The C library cache under attack and under mistakes, and what each case gets: the cases of
tests/test_c_cache.py and the table "C cache" of docs/errors.md.

Each case prepares a cache (a fresh ``$COOPGEN_CACHE`` in a temporary folder, usually holding one
build of a small library), then builds again; the outcome is either "rebuilt" (the library in place
is a fresh build whose SHA-256 is the recorded one; nothing planted was loaded) or the one-line
error the build raised. ``python tests/errors_doc.py`` rewrites the docs from the cases.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import stat
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from coopgen.backends import c_library

FOREIGN_UID = 12345  # a uid that is not the test's (chown needs root)
MARKER = "PLANTED-LIBRARY-RAN"
LIBRARY_C = "int small_answer(double *out) { out[0] = 42.0; return 0; }\n"
PLANT_C = (
    "#include <stdio.h>\n"
    "int small_answer(double *out) { out[0] = -1.0; return 0; }\n"
    "__attribute__((constructor)) static void planted(void) {\n"
    '    FILE *f = fopen("{marker}", "w"); if (f) { fputs("ran", f); fclose(f); }\n'
    "}\n"
)


@dataclass
class Cache:
    """One case's world: the cache root, the small library's source and header, a place for files."""

    root: Path
    source: Path
    header: Path
    work: Path
    compiler: str  # the real one, found before a case changes $CC

    def build(self) -> Path:
        return c_library.build_library(self.source, self.header)

    @property
    def marker(self) -> Path:
        return self.work / MARKER


@dataclass(frozen=True)
class Case:
    id: str
    setup: str  # what the case does, for the docs
    prepare: Callable[[Cache], None]
    expect: str  # "rebuilt" or "refused"
    fragment: str = ""  # a refusal's message contains it
    needs_root: bool = False
    note: str = ""  # added to a rebuild's outcome in the docs


def planted_library(cache: Cache) -> Path:
    """A library with the right symbol and a constructor that writes the marker when loaded."""
    src = cache.work / "plant.c"
    src.write_text(PLANT_C.replace("{marker}", str(cache.marker)))
    out = cache.work / "plant.so"
    subprocess.run([cache.compiler, *c_library.CFLAGS, "-o", str(out), str(src)], check=True)
    return out


def _built(cache: Cache) -> Path:
    return cache.build()


def truncate(cache: Cache) -> None:
    lib = _built(cache)
    data = lib.read_bytes()
    with open(lib, "r+b") as fh:  # in place, as a crash or a full disk leaves it
        fh.truncate(len(data) // 2)


def plant(cache: Cache) -> None:
    lib = _built(cache)
    lib.write_bytes(planted_library(cache).read_bytes())


def plant_without_record(cache: Cache) -> None:
    plant(cache)
    lib = _built_path(cache)
    lib.with_name(lib.name + c_library.HASH_SUFFIX).unlink()


def plant_symlink(cache: Cache) -> None:
    lib = _built(cache)
    target = planted_library(cache)
    lib.unlink()
    lib.symlink_to(target)


def _built_path(cache: Cache) -> Path:
    (folder,) = [p for p in cache.root.iterdir() if p.is_dir()]
    (lib,) = folder.glob("lib*.so")
    return lib


def chmod_root(mode: int) -> Callable[[Cache], None]:
    def prepare(cache: Cache) -> None:
        _built(cache)
        cache.root.chmod(mode)

    return prepare


def chmod_folder(mode: int) -> Callable[[Cache], None]:
    def prepare(cache: Cache) -> None:
        _built(cache)
        _built_path(cache).parent.chmod(mode)

    return prepare


def chown_root(cache: Cache) -> None:
    _built(cache)
    os.chown(cache.root, FOREIGN_UID, -1)


def chown_folder(cache: Cache) -> None:
    _built(cache)
    os.chown(_built_path(cache).parent, FOREIGN_UID, -1)


def root_is_a_file(cache: Cache) -> None:
    cache.root.write_text("not a folder\n")


def fake_compiler(cache: Cache, version: str, fail: bool = False) -> None:
    """$CC = a script printing ``version`` for --version and running the real compiler (or, with
    ``fail``, printing an error and exiting 1)."""
    real = cache.compiler
    script = cache.work / "fake-cc"
    body = (
        'echo "x.c:1:1: error: the compiler refused" >&2; echo "note: one more line" >&2; exit 1'
        if fail
        else f'exec {real} "$@"'
    )
    script.write_text(f'#!/bin/sh\nif [ "$1" = --version ]; then echo "{version}"; exit 0; fi\n{body}\n')
    script.chmod(0o755)
    os.environ["CC"] = str(script)


def compiler_changes(cache: Cache) -> None:
    fake_compiler(cache, "fake-cc 1.0")
    _built(cache)
    fake_compiler(cache, "fake-cc 2.0")


def compiler_fails(cache: Cache) -> None:
    fake_compiler(cache, "fake-cc 1.0", fail=True)


def no_compiler(cache: Cache) -> None:
    os.environ["CC"] = "no-such-c-compiler"


CASES: list[Case] = [
    Case("truncated-library", "the built library cut to half its size in place", truncate, "rebuilt"),
    Case("planted-library", "the library replaced by one whose constructor writes a file", plant, "rebuilt"),
    Case(
        "planted-without-record", "a planted library and no recorded SHA-256", plant_without_record, "rebuilt"
    ),
    Case("planted-symlink", "the library replaced by a symlink to a planted one", plant_symlink, "rebuilt"),
    Case(
        "world-writable-root",
        "the cache folder made mode 777",
        chmod_root(0o777),
        "refused",
        "others can write to it (mode 777)",
    ),
    Case(
        "group-writable-folder",
        "a library's folder made mode 770",
        chmod_folder(0o770),
        "refused",
        "others can write to it (mode 770)",
    ),
    Case(
        "foreign-root",
        f"the cache folder owned by uid {FOREIGN_UID}",
        chown_root,
        "refused",
        f"owned by uid {FOREIGN_UID}, not by you",
        needs_root=True,
    ),
    Case(
        "foreign-folder",
        f"a library's folder owned by uid {FOREIGN_UID}",
        chown_folder,
        "refused",
        f"owned by uid {FOREIGN_UID}, not by you",
        needs_root=True,
    ),
    Case(
        "root-is-a-file",
        "$COOPGEN_CACHE names a file",
        root_is_a_file,
        "refused",
        "exists and is not a folder",
    ),
    Case(
        "compiler-changed",
        "$CC's --version output changes between two builds",
        compiler_changes,
        "rebuilt",
        note="in a second <key> folder; the first build stays for the first compiler",
    ),
    Case(
        "compiler-fails",
        "$CC prints an error and exits 1",
        compiler_fails,
        "refused",
        "failed (",
    ),
    Case("no-compiler", "$CC names no program", no_compiler, "refused", "needs a C compiler"),
]


@contextlib.contextmanager
def world(folder: Path) -> Iterator[Cache]:
    """A fresh cache in ``folder`` with $COOPGEN_CACHE and $CC restored afterwards."""
    saved = {k: os.environ.get(k) for k in ("COOPGEN_CACHE", "CC")}
    work = folder / "work"
    work.mkdir()
    source, header = work / "small.c", work / "small.h"
    source.write_text(LIBRARY_C)
    header.write_text("int small_answer(double *out);\n")
    cache = Cache(folder / "cache", source, header, work, c_library.find_compiler())
    os.environ["COOPGEN_CACHE"] = str(cache.root)
    try:
        yield cache
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_case(case: Case, folder: Path) -> tuple[str, Cache | None, str]:
    """(outcome, the cache, the message): "rebuilt" with the SHA-256 check done, or the refusal's
    message with the case's folder written TMP. Raises AssertionError when the outcome is not the
    case's."""
    with world(folder) as cache:
        case.prepare(cache)
        try:
            lib = cache.build()
        except (c_library.CacheError, c_library.CompilerError) as exc:
            message = str(exc).replace(str(folder), "TMP").replace(f"(uid {os.geteuid()})", "(uid YOURS)")
            assert case.expect == "refused", f"{case.id}: refused: {message}"
            return "refused", cache, message
        assert case.expect == "rebuilt", f"{case.id}: built {lib}"
        assert lib.is_file() and not lib.is_symlink(), lib
        record = lib.with_name(lib.name + c_library.HASH_SUFFIX).read_text().strip()
        assert record == hashlib.sha256(lib.read_bytes()).hexdigest()
        note = f", {case.note}" if case.note else ""
        return "rebuilt", cache, f"rebuilt: a new build matching its recorded SHA-256 is loaded{note}"


def answer_of(lib: Path) -> float:
    """small_answer() of a built library, in a child process (nothing is loaded into the tests)."""
    code = (
        "import ctypes, sys\n"
        "lib = ctypes.CDLL(sys.argv[1]); out = (ctypes.c_double * 1)()\n"
        "lib.small_answer(out); print(out[0])\n"
    )
    run = subprocess.run([sys.executable, "-c", code, str(lib)], capture_output=True, text=True, check=True)
    return float(run.stdout)


def mode_of(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)
