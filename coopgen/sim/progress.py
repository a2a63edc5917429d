"""Progress of long runs on stderr."""

from __future__ import annotations

import sys
import time
from typing import Any


class ProgressBar:
    """A plain-text bar on stderr that appears only once a run has taken more than ``after``
    seconds (short runs print nothing)."""

    def __init__(self, label: str, after: float = 1.0, stream: Any = None, width: int = 30):
        self.label, self.after, self.width = label, after, width
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        self.shown = False
        self.last = -1

    def __call__(self, fraction: float) -> None:
        elapsed = time.perf_counter() - self.start
        if elapsed < self.after and fraction < 1:
            return
        if not self.shown and fraction >= 1:
            return  # finished before it was worth showing
        self.shown = True
        filled = int(round(self.width * fraction))
        percent = int(100 * fraction)
        tty = getattr(self.stream, "isatty", lambda: False)()
        if not tty and percent // 25 == self.last // 25 and fraction < 1:
            return  # in a log file, one line per quarter
        self.last = percent
        bar = "#" * filled + "." * (self.width - filled)
        start, end = ("\r", "\n" if fraction >= 1 else "") if tty else ("", "\n")
        self.stream.write(f"{start}{self.label} [{bar}] {percent:3d}% {elapsed:5.1f} s{end}")
        self.stream.flush()
