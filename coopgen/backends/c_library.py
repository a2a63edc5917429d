"""Compiling a system's generated C into a shared library, once, in a cache.

The cache folder is named by a hash of the sources and the compile command, so a changed source or
compiler builds anew and an unchanged one is reused across processes.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CFLAGS = ("-std=c99", "-O3", "-fPIC", "-shared")


class CompilerError(RuntimeError):
    """No C compiler, or the generated source did not compile."""


def cache_root() -> Path:
    """``$COOPGEN_CACHE``, else ``$XDG_CACHE_HOME/coopgen``, else ``~/.cache/coopgen``."""
    if os.environ.get("COOPGEN_CACHE"):
        return Path(os.environ["COOPGEN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "coopgen"


def find_compiler() -> str:
    """``$CC``, else ``cc`` on the PATH."""
    cc = os.environ.get("CC") or "cc"
    path = shutil.which(cc)
    if path is None:
        raise CompilerError(
            f"backend 'c' needs a C compiler: {cc!r} is not on the PATH "
            "(install one, e.g. gcc or clang, or set CC to its path); backend='casadi' needs none"
        )
    return path


def digest_of(*parts: bytes) -> str:
    digest = hashlib.sha256()
    for part in parts:
        digest.update(hashlib.sha256(part).digest())
    return digest.hexdigest()[:24]


def build_library(source: Path, header: Path) -> Path:
    """Compile ``source`` into ``<cache>/<hash>/lib<stem>.so`` unless it is there already."""
    cc = find_compiler()
    lib_name = f"lib{source.stem}{'.dylib' if sys.platform == 'darwin' else '.so'}"
    command = [cc, *CFLAGS, "-I", str(header.parent), "-o", "{out}", str(source), "-lm"]
    folder = cache_root() / digest_of(source.read_bytes(), header.read_bytes(), " ".join(command).encode())
    return compile_once(folder / lib_name, command, str(source))


def compile_once(target: Path, command: list[str], what: str) -> Path:
    """Run ``command`` (``{out}`` standing for the output file) to make ``target`` unless it
    exists. It builds beside the target, then renames: concurrent builders never see a
    half-written file."""
    if target.exists():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    os.close(fd)
    try:
        run = subprocess.run(
            [tmp if part == "{out}" else part for part in command], capture_output=True, text=True
        )
        if run.returncode != 0:
            raise CompilerError(f"compiling {what} failed ({' '.join(command)}):\n{run.stderr}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target
