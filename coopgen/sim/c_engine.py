"""The whole-run engine: the system's generated C simulator (``<prefix>_simulate_<controller>``),
one call per run, logging into arrays allocated here. It computes what the plain Python loop
computes (tested to 1e-9). A model on the CasADi backend compiles its system's C for it, once."""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..backends.c import ERR_DIVERGED, ERR_NO_CLOSURE, ERR_NOT_FINITE, ERR_SINGULAR, CBackend
from ..backends.c_library import CompilerError
from ..control.base import REFERENCE_INPUTS
from .casadi_engine import Found
from .log import Array, Stop
from .setup import RunSetup

if TYPE_CHECKING:
    from ..model import Model

_COMPILED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # Model -> CBackend
REASONS = {
    ERR_NOT_FINITE: "the state became non-finite",
    ERR_SINGULAR: "the plant's H(q) is not positive definite for its parameters",
    ERR_NO_CLOSURE: "the following arms cannot keep their contacts: q left the closed chain's workspace",
}


def compiled(model: Model) -> CBackend:
    """The model's C backend, or its system's C compiled for it (raises CompilerError)."""
    if isinstance(model.backend, CBackend):
        return model.backend
    backend = _COMPILED.get(model)
    if backend is None:
        backend = _COMPILED[model] = CBackend(model.folder, model.info)
    return backend


def unavailable(s: RunSetup) -> str | None:
    """Why the C cannot run this setup (None: it can)."""
    if s.regressor_name is None:
        return "the regressor is a CasADi Function, not one of the system's C functions"
    why = s.ctrl.c_unsupported()
    if why is not None:
        return why
    try:
        backend = compiled(s.model)
    except (CompilerError, FileNotFoundError) as exc:
        return str(exc)
    if s.regressor_name != "Y" and s.regressor_name not in backend.specs:
        return f"the system's C has no {s.regressor_name!r}"
    return None


def run_c(
    s: RunSetup, dt: float, steps: int, R: Array, d: Array, hold: int, x0: Array,
    first_bad: Found, progress: Callable[[float], None] | None,
) -> tuple[Array, Array, Array, list[Array], Stop | None]:  # fmt: skip
    """The arguments and results of :func:`coopgen.sim.casadi_engine.run_casadi`, except that the
    arrays hold every ``s.decimation``-th step only."""
    backend, ctrl, n = compiled(s.model), s.ctrl, s.model.n
    spec = ctrl.simulation
    own = ctrl.step.inputs[len(REFERENCE_INPUTS) :]
    values = dict(zip(own, ctrl.step_inputs(x0[2 * n :])))
    values |= {
        "q0": x0[:n],
        "qd0": x0[n : 2 * n],
        "regressor": None if s.regressor_name == "Y" else s.regressor_name,
        "ref": R,
        "dist": d if np.any(d) else None,
        "plant_pi": s.plant_pi,
        "friction": s.friction,
        "friction_speed": s.friction_speed,
        # the C checks that every array is finite: a joint without a limit gets the largest double,
        # which clips no finite torque
        "effort": None if s.effort is None else np.minimum(s.effort, np.finfo(float).max),
        "dt": dt,
        "steps": steps,
        "hold": hold,
        "decimation": s.decimation,
        "error_bound": s.error_bound,
    }
    code, outputs = backend.run(spec.name, *[values[a] for a in spec.inputs])
    out = dict(zip(spec.outputs, outputs))
    stop = out["stopped_at"]
    rows = len(out["log_V"]) if code == 0 else (stop + s.decimation - 1) // s.decimation
    parts = [out["log_q"], out["log_qd"]] + ([out[f"log_{ctrl.state.name}"]] if ctrl.state else [])
    X = np.hstack(parts)[:rows]
    signals = [out[f"log_{sig.name}"][:rows] for sig in ctrl.signals]
    bad = None
    if code != 0:
        if code in (ERR_DIVERGED, ERR_NO_CLOSURE):  # the Python engines' own wording of why
            found = first_bad(out["q_stop"][None, :], R[2 * stop, :n][None, :])
            reason = found[1] if found is not None else REASONS.get(code, "the error bound was exceeded")
        else:
            reason = REASONS.get(code, f"C error {code}")
        bad = Stop(stop, reason)
    if progress is not None and bad is None:
        try:
            progress(1.0)
        except Exception as exc:  # noqa: BLE001 - as the other engines: the run goes back with the error
            rows = max(rows - 1, 0)
            bad = Stop(rows * s.decimation, f"{type(exc).__name__}: {exc}", exc)
    return X, out["log_tau"][:rows], out["log_V"][:rows], signals, bad
