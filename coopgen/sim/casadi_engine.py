"""The composed engine: controller, plant and the controller's state flow built from the generated
CasADi Functions into one RK4 step, evaluated for chunks of steps with ``mapaccum`` (one Python call
per chunk). It computes what the plain Python loop computes (tested)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from ..control import CASADI
from .log import Array, Stop
from .setup import RunSetup, applied_torque, friction_torque

CHUNK = 2000  # steps per CasADi call: the granularity of the progress bar and of divergence checks
Found = Callable[[Array, Array], tuple[int, str] | None]  # (states, q_des) -> first bad row


def signal_sizes(s: RunSetup) -> list[int]:
    sizes = s.model.sizes
    return [sizes[sig.size] for sig in s.ctrl.signals]


def step_function(s: RunSetup, dt: float, sampled: bool) -> ca.Function:
    """One closed-loop RK4 step as a CasADi Function.

    Inputs: z (state (q, q', x_ctrl) and, when sampled, the held torque and state rate), the
    reference at t, t + dt/2, t + dt (9n), the disturbance torque at the same times (3n), the
    sample flag. Outputs: z at t + dt, then tau and V at t, then the controller's signals at t."""
    m, n = s.model, s.model.n
    Yf = s.regressor
    FD, Hf = m.backend.casadi_function("forward_dynamics"), m.backend.casadi_function("H")
    ctrl = s.ctrl
    nc = len(ctrl.initial_state())
    nx = 2 * n + nc
    nz = nx + ((n + nc) if sampled else 0)
    z = ca.SX.sym("z", nz)
    ref = ca.SX.sym("ref", 9 * n)
    dist = ca.SX.sym("dist", 3 * n)
    flag = ca.SX.sym("sample")
    refs = [tuple(ref[3 * n * j + n * i : 3 * n * j + n * (i + 1)] for i in range(3)) for j in range(3)]
    dists = [dist[n * j : n * (j + 1)] for j in range(3)]
    plant_pi = ca.DM(s.plant_pi)

    def split(x: Any) -> tuple[Any, Any, Any]:
        return x[:n], x[n : 2 * n], x[2 * n : nx]

    def rhs(x: Any, j: int, held: tuple | None) -> tuple[Any, Any]:
        q, qd, xc = split(x)
        if held is None:
            out = ctrl.control(CASADI, Yf, q, qd, refs[j], xc)
            tau, rate = out.tau, out.rate
        else:
            tau, rate = held
        applied = applied_torque(s, CASADI, tau)
        torque = applied + friction_torque(s, CASADI, applied, qd) + dists[j]
        parts = [qd, FD(q, qd, torque, plant_pi)] + ([rate] if nc else [])
        return ca.vertcat(*parts), tau

    x = z[:nx]
    q0, qd0, xc0 = split(x)
    now = ctrl.control(CASADI, Yf, q0, qd0, refs[0], xc0)
    held = None
    if sampled:
        tau_h = ca.if_else(flag, now.tau, z[nx : nx + n])
        rate_h = ca.if_else(flag, now.rate, z[nx + n :]) if nc else None
        held = (tau_h, rate_h)
    k1, tau0 = rhs(x, 0, held)
    k2, _ = rhs(x + dt / 2 * k1, 1, held)
    k3, _ = rhs(x + dt / 2 * k2, 1, held)
    k4, _ = rhs(x + dt * k3, 2, held)
    x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    if nc:
        x_next = ca.vertcat(x_next[: 2 * n], ctrl.project(CASADI, x_next[2 * n :]))
    z_next = (
        ca.vertcat(x_next, *held) if sampled and nc else ca.vertcat(x_next, held[0]) if sampled else x_next
    )
    V = ctrl.lyapunov(CASADI, Hf(q0, plant_pi), q0, qd0, refs[0], xc0, plant_pi)
    signals = [now.signals[sig.name] for sig in ctrl.signals]
    names = ["z_next", "tau", "V"] + [sig.name for sig in ctrl.signals]
    return ca.Function("closed_loop_step", [z, ref, dist, flag], [z_next, tau0, V, *signals],
                       ["z", "ref", "dist", "sample"], names)  # fmt: skip


def run_casadi(
    s: RunSetup, dt: float, steps: int, R: Array, d: Array, hold: int, x0: Array,
    first_bad: Found, progress: Callable[[float], None] | None,
) -> tuple[Array, Array, Array, list[Array], Stop | None]:  # fmt: skip
    """Run ``steps`` steps from x0; ``R`` is the reference (q_d, q_d', q_d'') on the half-step grid,
    (2 steps + 1, 3n), ``d`` the disturbance there. Returns (states, tau, V, signals, stop), where
    stop (None for a complete run) says where the run ended and why: the first bad state, or an
    unexpected error, with every step before it."""
    n = s.model.n
    nc = len(s.ctrl.initial_state())
    sampled = hold > 0
    step = step_function(s, dt, sampled)
    nx = len(x0)
    # Per step k: the reference and disturbance at t_k, t_k + dt/2, t_k + dt (grid rows 2k, 2k+1, 2k+2).
    refs = np.hstack([R[0:-1:2], R[1::2], R[2::2]])  # (N, 9n)
    dists = np.hstack([d[0:-1:2], d[1::2], d[2::2]])
    flags = (np.arange(steps) % max(hold, 1) == 0).astype(float)
    chunk = min(CHUNK, steps)
    fold = step.mapaccum("closed_loop", chunk, [0], [0])
    z = np.concatenate([x0, np.zeros(n + nc)]) if sampled else x0
    nsig = len(s.ctrl.signals)
    states, taus, Vs = [x0[None, :]], [], []
    sigs: list[list[Array]] = [[] for _ in range(nsig)]
    bad: Stop | None = None
    done = 0  # steps computed and checked
    try:
        for start in range(0, steps, chunk):
            stop = min(start + chunk, steps)
            pad = chunk - (stop - start)
            cols = [np.pad(a[start:stop], ((0, pad), (0, 0)), mode="edge").T for a in (refs, dists)]
            fl = np.pad(flags[start:stop], (0, pad), mode="edge")[None, :]
            out = [np.asarray(o.full()) for o in fold(z, cols[0], cols[1], fl)]
            keep = stop - start
            Z = out[0][:, :keep].T
            states.append(Z[:, :nx])
            taus.append(out[1][:, :keep].T)
            Vs.append(out[2][0, :keep])
            for i in range(nsig):
                sigs[i].append(out[3 + i][:, :keep].T)
            found = first_bad(Z[:, :nx], R[2 * (start + 1) : 2 * stop + 1 : 2, :n])
            if found is not None:
                bad = Stop(start + 1 + found[0], found[1])  # index of the first bad state on the step grid
                break
            done = stop
            z = Z[-1]
            if progress is not None:
                progress(stop / steps)
    except Exception as exc:  # noqa: BLE001 - the steps so far go back with the error
        bad = Stop(done, f"{type(exc).__name__}: {exc}", exc)
    X = np.vstack(states)
    tau = np.vstack(taus) if taus else np.zeros((0, n))
    V = np.concatenate(Vs) if Vs else np.zeros(0)
    signals = [np.vstack(parts) if parts else np.zeros((0, w)) for parts, w in zip(sigs, signal_sizes(s))]
    if bad is not None:
        k = bad.index
        return X[:k], tau[:k], V[:k], [sg[:k] for sg in signals], bad
    # The outputs at the final time come from one more evaluation of the step at t_N.
    last = np.concatenate([R[-1]] * 3)
    final = step(np.concatenate([X[-1], z[nx:]]) if sampled else X[-1], last, np.tile(d[-1], 3), 1.0)
    tau = np.vstack([tau, np.asarray(final[1].full()).T])
    V = np.concatenate([V, np.asarray(final[2].full()).ravel()])
    signals = [np.vstack([sg, np.asarray(f.full()).T]) for sg, f in zip(signals, final[3:])]
    if sampled:
        tau[-1] = tau[-2]  # the held torque, not a new sample
    return X, tau, V, signals, None
