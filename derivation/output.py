"""Writing into an output folder so that a crash at any moment leaves it usable.

Each system is written into a staging folder next to its place (``.<name>.new-<pid>``) and then
exchanged with the old one in one atomic step (Linux ``renameat2(RENAME_EXCHANGE)``; elsewhere two
renames, with the old folder kept as ``.<name>.old-<pid>`` until the new one is in place and
restored on the next run if the process died between them). Root files (``index.json``) are
replaced with ``os.replace``. Leftovers of killed runs are cleaned when the next run starts.
``fault`` is called with the name of each step, so that tests can inject a crash anywhere.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import re
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

LEFTOVER = re.compile(r"^\.(?P<name>.+)\.(?P<kind>new|old)-(?P<pid>\d+)(?:-\w+)?$")
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def no_fault(step: str) -> None:
    """The default fault hook: a real run has no injected failure."""


Fault = Callable[[str], None]


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two existing paths; False where the system cannot."""
    libc_name = ctypes.util.find_library("c")
    if libc_name is None:
        return False
    try:
        libc = ctypes.CDLL(libc_name, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    renameat2.restype = ctypes.c_int
    return renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover(root: Path) -> list[str]:
    """Undo what killed runs left in ``root``: restore a system whose old folder was moved aside
    but whose new one never arrived, and delete staging and old folders of dead processes.
    Returns what was done, one line each."""
    done: list[str] = []
    if not root.is_dir():
        return done
    for entry in sorted(root.iterdir()):
        m = LEFTOVER.match(entry.name)
        if m is None or _alive(int(m["pid"])):
            continue
        target = root / m["name"]
        if m["kind"] == "old" and not target.exists():
            entry.rename(target)
            done.append(f"restored {target.name} from an interrupted run")
        else:
            shutil.rmtree(entry, ignore_errors=True) if entry.is_dir() else entry.unlink()
            done.append(f"removed {entry.name}, left by an interrupted run")
    return done


def staging_folder(root: Path, name: str) -> Path:
    """A fresh folder next to ``root/name`` to write the new version into."""
    root.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{name}.new-{os.getpid()}-", dir=root))


def install_folder(staged: Path, target: Path, fault: Fault = no_fault) -> None:
    """Put ``staged`` where ``target`` is, atomically where the system allows."""
    staged.chmod(0o755)
    if not target.exists():
        fault(f"install {target.name}")
        staged.rename(target)
        return
    if _exchange(staged, target):
        fault(f"exchanged {target.name}")
        shutil.rmtree(staged)  # now the old version
        return
    old = target.with_name(f".{target.name}.old-{os.getpid()}")
    target.rename(old)
    try:
        fault(f"moved {target.name} aside")
        staged.rename(target)
    except BaseException:  # an exception, not a death: put the old version back now
        old.rename(target)
        raise
    shutil.rmtree(old)


def write_file(target: Path, text: str, fault: Fault = no_fault) -> None:
    """Replace ``target`` with ``text`` atomically (a temporary file beside it, then os.replace)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.new-{os.getpid()}-", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)
        fault(f"write {target.name}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def remove_folder(target: Path, fault: Fault = no_fault) -> None:
    """Remove a system folder that no longer belongs in the output (moved aside, then deleted)."""
    old = target.with_name(f".{target.name}.old-{os.getpid()}-removed")
    target.rename(old)
    try:
        fault(f"removed {target.name}")
    finally:  # it is going either way; an exception must not leave it behind
        shutil.rmtree(old)
