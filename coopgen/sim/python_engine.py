"""The reference engine: the plain RK4 loop over numeric calls of the model, no composed graph."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .. import cooperative
from ..control import NUMPY
from ..errors import NO_CLOSURE, NOT_FINITE, EvaluationError
from .casadi_engine import CHUNK, Found, signal_sizes
from .log import Array, Stop
from .setup import RunSetup, applied_torque, friction_torque


def _numeric(f: Any) -> Callable[..., Array]:
    def call(*args: Array) -> Array:
        out = f(*args)
        return np.asarray(out.full() if hasattr(out, "full") else out, dtype=float)

    return call


def _refused(s: RunSetup, exc: EvaluationError, q: Array) -> str:
    """The reason a step the model refused gives, in the words of the composed engine's checks."""
    if exc.reason == NO_CLOSURE:
        residual = cooperative.closure_residual(s.model, q)
        where = np.round(q, 4).tolist()
        return f"the closed chain lost a contact at q = {where} rad (contact residual {residual:.3g} m)"
    return f"the state became non-finite ({exc})"


def run_python(
    s: RunSetup, dt: float, steps: int, R: Array, d: Array, hold: int, x0: Array,
    first_bad: Found, progress: Callable[[float], None] | None,
) -> tuple[Array, Array, Array, list[Array], Stop | None]:  # fmt: skip
    """The arguments and results of :func:`coopgen.sim.casadi_engine.run_casadi`."""
    m, n, ctrl = s.model, s.model.n, s.ctrl
    nc = len(ctrl.initial_state())
    name = s.regressor_name
    regress = _numeric(s.regressor) if name is None else (lambda *args: m.backend.call(name, *args))
    stage_q = [x0[:n]]  # the configuration of the stage being evaluated (for a refusal's message)

    def r(j: int) -> tuple[Array, Array, Array]:
        return R[j, :n], R[j, n : 2 * n], R[j, 2 * n :]

    def control(x: Array, j: int) -> Any:
        return ctrl.control(NUMPY, regress, x[:n], x[n : 2 * n], r(j), x[2 * n :])

    def rhs(x: Array, j: int, held: tuple | None) -> tuple[Array, Array]:
        q, qd = x[:n], x[n : 2 * n]
        stage_q[0] = q
        if held is None:
            out = control(x, j)
            tau, rate = out.tau, out.rate
        else:
            tau, rate = held
        applied = applied_torque(s, NUMPY, tau)
        torque = applied + friction_torque(s, NUMPY, applied, qd) + d[j]
        if not np.all(np.isfinite(torque)):  # the law overflowed (a huge state): the run diverged
            raise EvaluationError(f"the torque is not finite: {torque.tolist()}", NOT_FINITE)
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
    stop: Stop | None = None
    k = 0
    try:
        for k in range(steps):
            j = 2 * k
            if hold > 0 and k % hold == 0:
                out = control(x, j)
                held = (out.tau, out.rate)
            V, sg = outputs(x, j)
            try:
                k1, tau0 = rhs(x, j, held)
                k2, _ = rhs(x + dt / 2 * k1, j + 1, held)
                k3, _ = rhs(x + dt / 2 * k2, j + 1, held)
                k4, _ = rhs(x + dt * k3, j + 2, held)
            except EvaluationError as exc:  # a stage the model refuses: the run ends at x_k
                stop = Stop(k + 1, _refused(s, exc, stage_q[0]))
                taus.append(held[0] if held is not None else control(x, j).tau), Vs.append(V), sigs.append(sg)
                break
            taus.append(tau0), Vs.append(V), sigs.append(sg)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if nc:
                x[2 * n :] = ctrl.project(NUMPY, x[2 * n :])
            found = first_bad(x[None, :], R[j + 2][None, :n])
            if found is not None:
                stop = Stop(k + 1, found[1])
                break
            X.append(x)
            if progress is not None and (k + 1) % CHUNK == 0:
                progress((k + 1) / steps)
    except Exception as exc:  # noqa: BLE001 - the steps so far go back with the error
        stop = Stop(k, f"{type(exc).__name__}: {exc}", exc)
    if stop is not None:
        i = stop.index
        return _stack(s, X[:i], taus[:i], Vs[:i], sigs[:i]) + (stop,)
    tau_N = held[0] if held is not None else control(x, 2 * steps).tau
    V, sg = outputs(x, 2 * steps)
    taus.append(tau_N), Vs.append(V), sigs.append(sg)
    return _stack(s, X, taus, Vs, sigs) + (None,)


def _stack(s: RunSetup, X: list, taus: list, Vs: list, sigs: list) -> tuple[Array, Array, Array, list[Array]]:
    """The rows as arrays (of the right widths also when a run ended before its first step)."""
    n, widths = s.model.n, signal_sizes(s)
    width = 2 * n + len(s.ctrl.initial_state())
    signals = [
        np.array([row[i] for row in sigs], dtype=float).reshape(len(sigs), w) for i, w in enumerate(widths)
    ]
    tau = np.array(taus, dtype=float).reshape(len(taus), n)
    return np.array(X, dtype=float).reshape(len(X), width), tau, np.array(Vs, dtype=float), signals
