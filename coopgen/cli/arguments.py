"""Argument types of the command line: each checks its value when the command line is read, before
any work, so that a bad value is one line naming the option (``argparse`` prefixes the option)."""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def checked(what: str, accept: Callable[[float], bool]) -> Callable[[str], float]:
    """A type: a number for which ``accept`` holds, else the error "expected WHAT, got TEXT"."""

    def parse(text: str) -> float:
        value = _number(text)
        if not accept(value):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    parse.__name__ = what  # argparse names the type in some messages
    return parse


positive = checked("a positive finite number", lambda x: math.isfinite(x) and x > 0)
non_negative = checked("a finite number >= 0", lambda x: math.isfinite(x) and x >= 0)
percent = checked("a percentage from 0 to 100", lambda x: 0 <= x <= 100)
positive_or_inf = checked("a positive number (or inf for none)", lambda x: x > 0)


def numbers(text: str) -> list[float]:
    """Comma-separated finite numbers."""
    try:
        values = [float(x) for x in text.replace(";", ",").split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated finite numbers, got {text!r}")
    return values


def waypoints(text: str) -> np.ndarray:
    """``x,y,z; x,y,z; ...`` in metres, finite."""
    try:
        pts = [[float(x) for x in point.split(",")] for point in text.split(";") if point.strip()]
        arr = np.array(pts, dtype=float)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'x,y,z; x,y,z; ...' in metres, got {text!r}") from None
    if arr.ndim != 2 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
        raise argparse.ArgumentTypeError(f"expected 'x,y,z; x,y,z; ...' of finite metres, got {text!r}")
    return arr


def output_folder(text: str) -> Path:
    """A folder the command can write into: an existing writable folder, or a new one whose nearest
    existing parent is a writable folder (it is created when the command writes)."""
    path = Path(text)
    try:
        if path.exists() and not path.is_dir():
            raise argparse.ArgumentTypeError(f"{path} exists and is not a folder")
        parent = path
        while not parent.exists():
            parent = parent.parent
    except OSError as exc:  # a parent that cannot be searched
        raise argparse.ArgumentTypeError(f"{path}: {exc.strerror}") from None
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: {parent} is a file, not a folder")
    try:  # the one reliable test of writing is to write (permissions, ACLs, read-only mounts)
        fd, probe = tempfile.mkstemp(prefix=".coopgen-probe-", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        where = "cannot write in it" if parent == path else f"cannot create it in {parent}"
        raise argparse.ArgumentTypeError(f"{path}: {where} ({exc.strerror})") from None
    return path
