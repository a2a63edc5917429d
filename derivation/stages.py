"""Timing the stages of a derivation (kinematics, dynamics, regressor, base parameters, each
emitter), for the progress lines and the per-stage summary of ``coopgen derive``.

``stage(name)`` is a context manager that adds its time to the recorder active in this context
(``recording``), and does nothing when none is; so the derivation's functions time themselves
without a clock being passed through every call."""

from __future__ import annotations

import contextlib
import contextvars
import time
from collections.abc import Callable, Iterator

_ACTIVE: contextvars.ContextVar[StageTimes | None] = contextvars.ContextVar("stage_times", default=None)


class StageTimes:
    """Seconds per stage, in the order the stages first ran; ``on_start`` is told each start."""

    def __init__(self, on_start: Callable[[str], None] | None = None):
        self.seconds: dict[str, float] = {}
        self.on_start = on_start

    def summary(self) -> str:
        return ", ".join(f"{name} {s:.1f} s" for name, s in self.seconds.items())


@contextlib.contextmanager
def recording(times: StageTimes) -> Iterator[StageTimes]:
    token = _ACTIVE.set(times)
    try:
        yield times
    finally:
        _ACTIVE.reset(token)


@contextlib.contextmanager
def stage(name: str) -> Iterator[None]:
    times = _ACTIVE.get()
    if times is not None and times.on_start is not None:
        times.on_start(name)
    t0 = time.perf_counter()
    try:
        yield
    finally:
        if times is not None:
            times.seconds[name] = times.seconds.get(name, 0.0) + time.perf_counter() - t0
