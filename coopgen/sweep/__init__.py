"""Sweeps: one scenario run many times (Monte-Carlo over the plant's parameters, gains on a grid),
on all cores or a Dask cluster, one Parquet row per run. ``coopgen sweep`` is the command."""

from __future__ import annotations

from .runner import SweepSpec, run_chunk
from .sampling import Sample, draw_samples
from .sweep import run_sweep

__all__ = ["Sample", "SweepSpec", "draw_samples", "run_chunk", "run_sweep"]
