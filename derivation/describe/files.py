"""Reading a description file: bytes to a TOML table, every failure one line naming the file.

A missing file, a directory or other non-regular file, an unreadable or oversized file, binary or
non-UTF-8 bytes and invalid TOML (the parser's message carries the line and column; a duplicate
key is one of them) all raise :class:`DescriptionError` as ``FILE: why``.
"""

from __future__ import annotations

import hashlib
import re
import tomllib
from pathlib import Path
from typing import Any

from .fields import DescriptionError, FieldReader
from .schema import MAX_FILE_BYTES

KINDS = ("arm", "cooperative", "urdf", "cell")
ARM_FILE_PART = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")


def read_bytes(path: Path) -> bytes:
    """The file's bytes; only a regular file of at most MAX_FILE_BYTES is read."""
    try:
        if not path.exists():
            raise DescriptionError(f"{path}: no such file")
        if path.is_dir():
            raise DescriptionError(f"{path}: is a directory, not a description file")
        if not path.is_file():
            # A FIFO or device would block or never end.
            raise DescriptionError(f"{path}: not a regular file")
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise DescriptionError(f"{path}: cannot read: {exc.strerror or exc.__class__.__name__}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise DescriptionError(f"{path}: larger than {MAX_FILE_BYTES} bytes, not a description file")
    return raw


def read_toml(path: Path) -> tuple[dict, str]:
    """A description file's table and the sha256 of its bytes (named in generated headers)."""
    path = Path(path)
    raw = read_bytes(path)
    if b"\x00" in raw:
        raise DescriptionError(f"{path}: binary file (it contains NUL bytes), not a TOML description")
    try:
        text = raw.decode("utf-8-sig")  # an editor's byte-order mark is not an error
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise DescriptionError(f"{path}: not UTF-8 text (byte {exc.start}, line {line})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DescriptionError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise DescriptionError(f"{path}: not valid TOML: arrays or tables nested too deeply") from None
    return data, hashlib.sha256(raw).hexdigest()


def description_kind(path: Path) -> str:
    """The ``kind`` a description file declares ("arm" when it declares none)."""
    data, _ = read_toml(path)
    kind = data.get("kind", "arm")
    if kind not in KINDS:
        raise DescriptionError(
            f"{path}: field 'kind' = {str(kind)[:80]!r}: expected 'arm', 'cooperative', 'urdf' or 'cell'"
        )
    return kind


def referenced_file(r: FieldReader, path: Path, file: Any, where: str) -> Path:
    """An arm description next to the cooperative file (or below it): a relative path of plain
    names, no '..', resolving inside the cooperative file's folder."""
    if not isinstance(file, str) or not file or len(file) > 200:
        raise r.fail(where, file, "expected the file name of an arm description")
    parts = file.split("/")
    if file.startswith("/") or any(not ARM_FILE_PART.fullmatch(p) or p in (".", "..") for p in parts):
        raise r.fail(
            where, file, f"expected a relative path of names matching {ARM_FILE_PART.pattern}, no '..'"
        )
    folder = path.parent.resolve()
    target = (path.parent / file).resolve()
    if not target.is_relative_to(folder):
        raise r.fail(where, file, f"resolves outside the folder of {path.name}")
    if not target.is_file():
        raise r.fail(where, file, f"no such file next to {path.name}")
    if target == path.resolve():
        raise r.fail(where, file, "is this cooperative file itself")
    return path.parent / file
