"""Closed-loop simulation: the run (``simulate``), its record (``SimulationLog``), the two engines
and the disturbances of Section VII."""

from __future__ import annotations

from .log import SimulationDiverged, SimulationFailed, SimulationLog
from .progress import ProgressBar
from .setup import Disturbances
from .simulate import ERROR_BOUND, reference_times, simulate

__all__ = [
    "ERROR_BOUND",
    "Disturbances",
    "ProgressBar",
    "SimulationDiverged",
    "SimulationFailed",
    "SimulationLog",
    "reference_times",
    "simulate",
]
