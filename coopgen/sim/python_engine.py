"""The reference engine: the plain RK4 loop over numeric calls of the model, no composed graph."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..control import NUMPY
from .casadi_engine import CHUNK, Found
from .log import Array
from .setup import RunSetup, applied_torque, friction_torque


def _numeric(f: Any) -> Callable[..., Array]:
    def call(*args: Array) -> Array:
        out = f(*args)
        return np.asarray(out.full() if hasattr(out, "full") else out, dtype=float)

    return call


def run_python(
    s: RunSetup, dt: float, steps: int, R: Array, d: Array, hold: int, x0: Array,
    first_bad: Found, progress: Callable[[float], None] | None,
) -> tuple[Array, Array, Array, list[Array], tuple[int, str] | None]:  # fmt: skip
    """The arguments and results of :func:`coopgen.sim.casadi_engine.run_casadi`."""
    m, n, ctrl = s.model, s.model.n, s.ctrl
    nc = len(ctrl.initial_state())
    regress = _numeric(s.regressor)

    def r(j: int) -> tuple[Array, Array, Array]:
        return R[j, :n], R[j, n : 2 * n], R[j, 2 * n :]

    def control(x: Array, j: int) -> Any:
        return ctrl.control(NUMPY, regress, x[:n], x[n : 2 * n], r(j), x[2 * n :])

    def rhs(x: Array, j: int, held: tuple | None) -> tuple[Array, Array]:
        q, qd = x[:n], x[n : 2 * n]
        if held is None:
            out = control(x, j)
            tau, rate = out.tau, out.rate
        else:
            tau, rate = held
        applied = applied_torque(s, NUMPY, tau)
        torque = applied + friction_torque(s, NUMPY, applied, qd) + d[j]
        qdd = m.forward_dynamics(q, qd, torque, s.plant_pi)
        return np.concatenate([qd, qdd] + ([rate] if nc else [])), tau

    def outputs(x: Array, j: int) -> tuple[float, list[Array]]:
        out = control(x, j)
        H = m.H(x[:n], s.plant_pi)
        V = ctrl.lyapunov(NUMPY, H, x[:n], x[n : 2 * n], r(j), x[2 * n :], s.plant_pi)
        return float(V), [np.asarray(out.signals[sig.name]) for sig in ctrl.signals]

    x = x0.copy()
    X, taus, Vs, sigs = [x0], [], [], []
    held = None
    for k in range(steps):
        j = 2 * k
        if hold > 1 and k % hold == 0:
            out = control(x, j)
            held = (out.tau, out.rate)
        k1, tau0 = rhs(x, j, held)
        k2, _ = rhs(x + dt / 2 * k1, j + 1, held)
        k3, _ = rhs(x + dt / 2 * k2, j + 1, held)
        k4, _ = rhs(x + dt * k3, j + 2, held)
        V, sg = outputs(x, j)
        taus.append(tau0), Vs.append(V), sigs.append(sg)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if nc:
            x[2 * n :] = ctrl.project(NUMPY, x[2 * n :])
        found = first_bad(x[None, :], R[j + 2][None, :n])
        if found is not None:
            return _stack(X, taus, Vs, sigs, ctrl) + ((k + 1, found[1]),)
        X.append(x)
        if progress is not None and (k + 1) % CHUNK == 0:
            progress((k + 1) / steps)
    tau_N = held[0] if held is not None else control(x, 2 * steps).tau
    V, sg = outputs(x, 2 * steps)
    taus.append(tau_N), Vs.append(V), sigs.append(sg)
    return _stack(X, taus, Vs, sigs, ctrl) + (None,)


def _stack(X: list, taus: list, Vs: list, sigs: list, ctrl: Any) -> tuple[Array, Array, Array, list[Array]]:
    signals = [np.array([row[i] for row in sigs]) for i in range(len(ctrl.signals))]
    return np.array(X), np.array(taus), np.array(Vs), signals
