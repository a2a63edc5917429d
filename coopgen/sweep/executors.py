"""Where a sweep's chunks run: the processes of this machine (``concurrent.futures``, no service
needed) or a Dask distributed cluster (``--executor dask --scheduler ADDRESS``). Either way each
finished chunk's rows come back as soon as it is done, for the progress bar; the rows' order is
restored by the caller."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from ..errors import InputError
from .runner import SweepSpec, run_chunk
from .sampling import Sample

EXECUTORS = ("local", "dask")
Rows = list[dict[str, Any]]


def cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_local(spec: SweepSpec, chunks: list[list[Sample]], workers: int) -> Iterator[Rows]:
    """The chunks on ``workers`` processes of this machine (in this process for one worker)."""
    if workers == 1:
        for chunk in chunks:
            yield run_chunk(spec, chunk)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_chunk, spec, chunk) for chunk in chunks]
        for future in as_completed(futures):
            yield future.result()


def run_dask(spec: SweepSpec, chunks: list[list[Sample]], scheduler: str) -> Iterator[Rows]:
    """The chunks on the Dask cluster whose scheduler is at ``scheduler`` (its workers need
    coopgen installed, with the same generated systems)."""
    try:
        from distributed import Client
        from distributed import as_completed as finished
    except ImportError:
        raise InputError("--executor dask needs dask.distributed: pip install 'coopgen[sweep]'") from None
    with Client(scheduler, set_as_default=False) as client:
        futures = client.map(run_chunk, [spec] * len(chunks), chunks, pure=False)
        for future in finished(futures, loop=client.loop):
            yield future.result()


def executor(name: str, scheduler: str | None, workers: int | None) -> Callable[..., Iterator[Rows]]:
    """A function (spec, chunks) -> iterator of each finished chunk's rows."""
    if name not in EXECUTORS:
        raise InputError(f"--executor {name!r}: expected one of {', '.join(EXECUTORS)}")
    if name == "dask":
        if not scheduler:
            raise InputError("--executor dask: give the cluster's --scheduler ADDRESS (tcp://host:8786)")
        return lambda spec, chunks: run_dask(spec, chunks, scheduler)
    if scheduler:
        raise InputError(f"--scheduler {scheduler!r}: only for --executor dask")
    count = cores() if workers is None else workers
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InputError(f"--workers: expected a whole number >= 1, got {workers!r}")
    return lambda spec, chunks: run_local(spec, chunks, count)
