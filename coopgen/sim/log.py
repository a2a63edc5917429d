"""The record of one closed-loop run, and the error that stops a run early with the record so far."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass
class SimulationLog:
    """Every step of one run; arrays have one row per time t_k = k dt. ``signals`` holds what the
    controller logs (its state, e.g. ``pi_hat``, and its other signals, e.g. ``w`` and ``u``), also
    readable as attributes (``log.pi_hat``)."""

    system: str
    controller: str
    path: str
    dt: float
    t: Array
    q: Array
    qd: Array
    q_des: Array
    qd_des: Array
    qdd_des: Array
    tau: Array  # reduced joint torque applied over [t_k, t_k + dt)
    V: Array  # the controller's Lyapunov function at t_k
    signals: dict[str, Array] = field(default_factory=dict)
    tau_arms: Array | None = None  # cooperative systems: every arm's joint torques, arm after arm
    message: str = ""  # why the run stopped early, if it did
    saturated: Array | None = None  # with saturation: where |tau| exceeded the effort limit (steps x n)

    def __getattr__(self, name: str) -> Any:
        # Only reached for names that are not fields: the controller's signals.
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(f"{type(self).__name__} has no field or signal {name!r}")

    @property
    def e(self) -> Array:
        return self.q_des - self.q

    @property
    def ed(self) -> Array:
        return self.qd_des - self.qd

    def truncated(self, k: int) -> SimulationLog:
        """The first ``k`` rows."""
        cut = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for name, value in cut.items():
            if isinstance(value, np.ndarray):
                cut[name] = value[:k]
        cut["signals"] = {name: v[:k] for name, v in self.signals.items()}
        return SimulationLog(**cut)

    def metrics(self, final_window: float = 1.0) -> dict[str, list[float]]:
        """Per joint: max |e| and RMS e over the run and max |e| over the last ``final_window``
        seconds (degrees), and max |tau| (N m)."""
        e = np.degrees(self.e)
        final = self.t >= self.t[-1] - final_window - 1e-9 * self.dt
        return {
            "max_abs_error_deg": np.abs(e).max(axis=0).tolist(),
            "rms_error_deg": np.sqrt(np.mean(e**2, axis=0)).tolist(),
            "final_abs_error_deg": np.abs(e[final]).max(axis=0).tolist(),
            "max_abs_torque": np.abs(self.tau).max(axis=0).tolist(),
        }

    def save(self, path: str | Path, extra: dict[str, Array] | None = None) -> Path:
        """Write the log as a compressed ``.npz`` (arrays, the controller's signals, the
        metadata strings, and ``extra`` arrays, e.g. the tool's pose)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in vars(self).items() if isinstance(v, np.ndarray)}
        arrays.update(self.signals)
        arrays.update(e=self.e, ed=self.ed)
        arrays.update(extra or {})
        meta = {k: np.array(getattr(self, k)) for k in ("system", "controller", "path", "dt", "message")}
        np.savez_compressed(path, **arrays, **meta)
        return path


@dataclass(frozen=True)
class Stop:
    """Why and where an engine ended a run early: ``index`` is the number of steps kept (the state
    at that index was not), ``error`` the exception when the cause was an unexpected error rather
    than the run leaving its bounds."""

    index: int
    reason: str
    error: Exception | None = None


class SimulationDiverged(RuntimeError):
    """The run stopped early; ``log`` holds every step up to the last good one, ``t`` the time."""

    def __init__(self, message: str, t: float, log: SimulationLog):
        super().__init__(message)
        self.t = t
        self.log = log


class SimulationFailed(RuntimeError):
    """An unexpected error ended the run (its ``__cause__``); ``log`` holds the steps before it."""

    def __init__(self, message: str, t: float, log: SimulationLog):
        super().__init__(message)
        self.t = t
        self.log = log
