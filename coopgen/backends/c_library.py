"""Compiling a system's generated C into a shared library, once, in a cache that cannot be
poisoned or wedged.

Layout: ``<root>/<key>/lib<stem>.so`` and beside it ``lib<stem>.so.sha256``, the SHA-256 of the
library as built. ``<key>`` hashes the source, the header, the compile command and the compiler's
identity (its ``--version`` output), so a changed source or compiler builds anew and an unchanged
one is reused across processes. Every folder is created 0700, and a folder that is not the user's
or that others can write to is refused (:class:`CacheError`): whoever can write there could plant
a library that runs code when loaded. A library whose SHA-256 is not the recorded one (truncated,
replaced, or left by an older coopgen) is rebuilt, never loaded. A build writes into temporary
files beside its target and renames them into place (a reader never sees a half-written library,
and a library another process has loaded is never changed under it); they are removed on failure.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

CFLAGS = ("-std=c99", "-O3", "-fPIC", "-shared")
HASH_SUFFIX = ".sha256"
FOLDER_MODE = 0o700


class CompilerError(RuntimeError):
    """No C compiler, or the generated source did not compile."""


class CacheError(OSError):
    """A cache folder that is unsafe to load libraries from: not a folder, not the user's, or
    writable by others. The message names the folder and the fix."""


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


def compiler_identity(cc: str) -> str:
    """What ``cc --version`` prints (re-asked whenever the compiler's file changes)."""
    info = os.stat(cc)
    return _identity(cc, info.st_mtime_ns, info.st_size)


@functools.lru_cache(maxsize=16)
def _identity(cc: str, mtime_ns: int, size: int) -> str:
    try:
        run = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise CompilerError(f"backend 'c': the compiler {cc} does not run ({exc})") from None
    return f"{run.returncode}\n{run.stdout}\n{run.stderr}"


def private_folder(folder: Path) -> Path:
    """``folder``, created 0700 if missing; :class:`CacheError` unless it is a folder of this user
    that nobody else can write to."""
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        try:
            folder.mkdir(mode=FOLDER_MODE)
            os.chmod(folder, FOLDER_MODE)  # whatever the umask
        except FileExistsError:
            pass  # checked below, as every existing folder
        info = folder.stat()
    except OSError as exc:
        raise CacheError(f"C library cache {folder}: cannot create it ({exc.strerror}); {_FIX}") from None
    if not stat.S_ISDIR(info.st_mode):
        raise CacheError(f"C library cache {folder}: exists and is not a folder; {_FIX}")
    if info.st_uid != os.geteuid():
        raise CacheError(
            f"C library cache {folder}: owned by uid {info.st_uid}, not by you (uid {os.geteuid()}), so its "
            f"libraries are not yours to load; {_FIX}"
        )
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise CacheError(
            f"C library cache {folder}: others can write to it (mode {stat.S_IMODE(info.st_mode):o}) and "
            f"plant libraries; run chmod go-w {folder}, or {_FIX}"
        )
    return folder


_FIX = "set COOPGEN_CACHE to a folder of your own (it is created 0700)"


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def verified(lib: Path) -> bool:
    """Whether ``lib`` is a regular file of this user, unwritable by others, whose SHA-256 is the
    one recorded beside it."""
    record = lib.with_name(lib.name + HASH_SUFFIX)
    try:
        info = lib.lstat()
        if not stat.S_ISREG(info.st_mode) or info.st_uid != os.geteuid():
            return False
        if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
            return False
        return record.read_text(encoding="ascii").strip() == sha256_of(lib)
    except (OSError, UnicodeDecodeError):
        return False


def digest_of(*parts: bytes) -> str:
    digest = hashlib.sha256()
    for part in parts:
        digest.update(hashlib.sha256(part).digest())
    return digest.hexdigest()[:24]


def build_library(source: Path, header: Path) -> Path:
    """Compile ``source`` into ``<cache>/<key>/lib<stem>.so`` unless a verified build is there."""
    cc = find_compiler()
    lib_name = f"lib{source.stem}{'.dylib' if sys.platform == 'darwin' else '.so'}"
    command = [cc, *CFLAGS, "-I", str(header.parent), "-o", "{out}", str(source), "-lm"]
    parts = (
        source.read_bytes(),
        header.read_bytes(),
        " ".join(command).encode(),
        compiler_identity(cc).encode(),
    )
    key = digest_of(*parts)
    return compile_once(private_folder(cache_root()) / key / lib_name, command, str(source))


def compile_once(target: Path, command: list[str], what: str) -> Path:
    """Run ``command`` (``{out}`` standing for the output file) to make ``target`` unless a verified
    build is there: in a private folder, into temporary files beside the target that are renamed
    into place with the library's SHA-256 (concurrent builders never see a half-written file), and
    removed on failure."""
    folder = private_folder(target.parent)
    if verified(target):
        return target
    temporary = []
    try:
        for suffix in ("", HASH_SUFFIX):
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}{suffix}.", dir=folder)
            os.close(fd)
            temporary.append(tmp)
        run = subprocess.run(
            [temporary[0] if part == "{out}" else part for part in command], capture_output=True, text=True
        )
        if run.returncode != 0:
            shown = " ".join(str(target) if part == "{out}" else part for part in command)
            raise CompilerError(f"compiling {what} failed ({shown}): {_first_error(run)}")
        os.chmod(temporary[0], 0o700)
        Path(temporary[1]).write_text(sha256_of(Path(temporary[0])) + "\n", encoding="ascii")
        os.replace(temporary[0], target)
        os.replace(temporary[1], target.with_name(target.name + HASH_SUFFIX))
    finally:
        for tmp in temporary:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return target


def _first_error(run: subprocess.CompletedProcess) -> str:
    """The compiler's first error line, and how many lines it wrote."""
    lines = [line.strip() for line in run.stderr.splitlines() if line.strip()]
    if not lines:
        return f"exit status {run.returncode}, no message"
    first = next((line for line in lines if "error" in line.lower()), lines[0])
    more = f" (and {len(lines) - 1} more lines of compiler output)" if len(lines) > 1 else ""
    return first + more
