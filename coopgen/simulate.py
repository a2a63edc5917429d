"""Closed-loop simulation of a generated system under the adaptive or the robust controller.

The plant is the model itself with "true" parameters (a parameter set name or a vector), with the
optional disturbances of Section VII:

- joint friction of ``friction_percent`` p: each joint loses p % of the magnitude of its commanded
  torque, against its motion, tau_f,i = -(p/100) |tau_i| tanh(q'_i / v_s) (a Coulomb-type loss
  scaled to the command, as the paper's "average loss of 3 % at each joint", smoothed below the
  speed v_s = ``friction_speed`` so that RK4 stays accurate). For "paper" the reduced torque is the
  sum over both arms, so a loss of p % at every arm joint is a loss of p % of the reduced torque;
- an extra payload of ``payload_mass`` kg at the object's centre of mass: the plant's object mass
  parameter (pi12 = m_o for "paper") grows by that much, the controller is not told;
- a torque disturbance signal d(t) added at the joints.

Integration is fixed-step RK4 on x = (q, q', pi_hat) (the estimates are part of the state; with
the projection box they are clamped to it after each step, where the projected flow would have
stopped them). The control is either continuous (evaluated at every RK4 stage) or sampled at
``control_rate`` Hz with a zero-order hold of the torque and of the adaptation rate, as an embedded
controller would run. The log also holds every arm's joint torques for a cooperative system
(Model.distribute's split).

Two engines give the same numbers (tested): ``"casadi"`` composes controller, plant and adaptation
law from the generated Functions into one RK4 step and evaluates chunks of steps with
``mapaccum`` (one Python call per chunk), and ``"python"`` is the plain reference loop over numpy
calls. A state that turns non-finite or an error beyond ``error_bound`` stops the run with
:class:`SimulationDiverged`, which carries the log up to the last good step.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .controllers import CASADI, NUMPY, adaptive_law, robust_law, tracking_errors
from .model import as_vector
from .trajectories import JointReference, Path, QuinticTimeLaw, joint_reference

if TYPE_CHECKING:
    from .model import Model

Array = NDArray[np.float64]

ERROR_BOUND = 0.5  # rad: the paper's errors are fractions of a degree; half a radian is a failure
CHUNK = 2000  # steps per CasADi call: the granularity of the progress bar and of divergence checks


# --- configuration ---------------------------------------------------------------------------
@dataclass
class AdaptiveController:
    """tau = Y pi_hat + K_D sigma, pi_hat' = K_pi^-1 Y^T sigma, optional box [pi_lo, pi_hi]."""

    lam: ArrayLike
    kd: ArrayLike
    kpi: ArrayLike
    pi_hat0: ArrayLike
    pi_lo: ArrayLike | None = None
    pi_hi: ArrayLike | None = None
    sign: float = 1.0  # -1 flips the adaptation law; only to show that its sign matters
    kind: str = field(default="adaptive", init=False)


@dataclass
class RobustController:
    """tau = Y (pi0 + u) + K_D sigma with u of Eq. 30 (per parameter) or Eq. 27 (norm bound)."""

    lam: ArrayLike
    kd: ArrayLike
    pi0: ArrayLike
    rho: ArrayLike
    eps: ArrayLike
    norm_bound: bool = False
    sign: float = 1.0  # -1 flips the robust term u; only to show that its sign matters
    kind: str = field(default="robust", init=False)


Controller = AdaptiveController | RobustController


@dataclass
class Disturbances:
    """Section VII's unmodelled effects (see the module docstring for the friction law)."""

    friction_percent: float = 0.0
    friction_speed: float = 1e-2  # rad/s
    payload_mass: float = 0.0  # kg
    torque: Callable[[Array], Array] | None = None  # times (m,) -> torques (m, n), N m


class SimulationDiverged(RuntimeError):
    """The run stopped early; ``log`` holds every step up to the last good one, ``t`` the time."""

    def __init__(self, message: str, t: float, log: SimulationLog):
        super().__init__(message)
        self.t = t
        self.log = log


# --- log -------------------------------------------------------------------------------------
@dataclass
class SimulationLog:
    """Every step of one run; arrays have one row per time t_k = k dt."""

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
    V: Array  # Lyapunov function at t_k (without the parameter term for the robust law)
    pi_hat: Array | None = None  # adaptive only
    w: Array | None = None  # robust only: Y^T sigma
    u: Array | None = None  # robust only
    tau_arms: Array | None = None  # cooperative systems: every arm's joint torques, arm after arm
    message: str = ""  # why the run stopped early, if it did

    @property
    def e(self) -> Array:
        return self.q_des - self.q

    @property
    def ed(self) -> Array:
        return self.qd_des - self.qd

    def truncated(self, k: int) -> SimulationLog:
        """The first ``k`` rows."""
        out = SimulationLog(**{f: getattr(self, f) for f in self.__dataclass_fields__})
        for name, value in vars(out).items():
            if isinstance(value, np.ndarray) and name != "dt":
                setattr(out, name, value[:k])
        return out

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

    def save(self, path: str | FilePath) -> FilePath:
        """Write the log as a compressed ``.npz`` (arrays plus the metadata strings)."""
        path = FilePath(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in vars(self).items() if isinstance(v, np.ndarray)}
        arrays.update(e=self.e, ed=self.ed)
        meta = {k: np.array(getattr(self, k)) for k in ("system", "controller", "path", "dt", "message")}
        np.savez_compressed(path, **arrays, **meta)
        return path


# --- progress --------------------------------------------------------------------------------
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


# --- the closed loop -------------------------------------------------------------------------
def resolve_params(model: Model, params: str | ArrayLike, name: str = "plant") -> Array:
    """A parameter vector from a set name (``"table2"``) or numbers."""
    if isinstance(params, str):
        if params not in model.param_sets:
            raise ValueError(
                f"{name}: no parameter set {params!r}; {model.name!r} has {sorted(model.param_sets)}"
            )
        return model.param_sets[params].copy()
    return as_vector(params, model.n_params, name)


def payload_index(model: Model) -> int:
    """Index of the parameter that is the object's mass (pi12 = m_o for "paper")."""
    name = model.meta.get("object_mass_parameter")
    if name is None and model.kind == "cooperative" and "pi12" in model.param_names:
        name = "pi12"  # Eq. 33: pi12 = m_o
    if name is None or name not in model.param_names:
        raise ValueError(
            f"payload_mass: {model.name!r} carries no object, so it has no payload mass parameter"
        )
    return model.param_names.index(name)


@dataclass
class _Setup:
    """Everything a run needs, validated, as numbers."""

    model: Model
    ctrl: Controller
    plant_pi: Array
    lam: Array
    kd: Array
    friction: float
    friction_speed: float
    regressor: Any  # ca.Function (q, qd, v, a) -> Y
    kpi: Array | None = None
    pi_lo: Array | None = None
    pi_hi: Array | None = None
    pi_hat0: Array | None = None
    pi0: Array | None = None
    rho: Array | None = None
    eps: Array | None = None


def _symbolic(f: Any) -> ca.Function:
    """A CasADi Function that SX graphs can call: an MX one is expanded to SX."""
    if not isinstance(f, ca.Function):
        raise ValueError(f"regressor: expected a casadi.Function (q, qd, v, a) -> Y, got {type(f).__name__}")
    return f if f.is_a("SXFunction") else f.expand()


def _model_regressor(model: Model) -> Any:
    """The model's Y as a CasADi Function where the backend has one, else as a numeric callable
    (enough for the plain Python engine, e.g. on the C backend)."""
    function = getattr(model.backend, "function", None)
    return function("Y") if function is not None else model.Y


def _setup(
    model: Model, ctrl: Controller, plant: str | ArrayLike, dist: Disturbances, regressor: Any
) -> _Setup:
    n, p = model.n, model.n_params
    plant_pi = resolve_params(model, plant)
    if dist.payload_mass:
        plant_pi[payload_index(model)] += float(dist.payload_mass)
    if not (dist.friction_percent >= 0 and dist.friction_speed > 0):
        raise ValueError(
            f"friction_percent, friction_speed: expected >= 0 and > 0, "
            f"got {dist.friction_percent!r}, {dist.friction_speed!r}"
        )
    s = _Setup(
        model=model,
        ctrl=ctrl,
        plant_pi=plant_pi,
        lam=as_vector(ctrl.lam, n, "lam"),
        kd=as_vector(ctrl.kd, n, "kd"),
        friction=dist.friction_percent / 100.0,
        friction_speed=dist.friction_speed,
        regressor=_symbolic(regressor) if regressor is not None else _model_regressor(model),
    )
    if isinstance(ctrl, AdaptiveController):
        s.kpi = as_vector(ctrl.kpi, p, "kpi")
        if np.any(s.kpi <= 0):
            raise ValueError(f"kpi: K_pi must be positive definite, got {s.kpi.tolist()}")
        s.pi_hat0 = resolve_params(model, ctrl.pi_hat0, "pi_hat0")
        if (ctrl.pi_lo is None) != (ctrl.pi_hi is None):
            raise ValueError("pi_lo, pi_hi: give both bounds of the projection box or neither")
        if ctrl.pi_lo is not None:
            s.pi_lo = resolve_params(model, ctrl.pi_lo, "pi_lo")
            s.pi_hi = resolve_params(model, ctrl.pi_hi, "pi_hi")  # type: ignore[arg-type]
    else:
        s.pi0 = resolve_params(model, ctrl.pi0, "pi0")
        s.rho = resolve_params(model, ctrl.rho, "rho")
        eps = np.asarray(ctrl.eps, dtype=float)
        s.eps = np.full(p, float(eps)) if eps.size == 1 else as_vector(eps, p, "eps")
        if np.any(s.eps <= 0) or np.any(s.rho < 0):
            raise ValueError(f"eps, rho: need eps > 0 and rho >= 0, got {s.eps.tolist()}, {s.rho.tolist()}")
    return s


def _control(
    s: _Setup, ops: Any, Y: Callable, q: Any, qd: Any, pi_hat: Any, r: tuple
) -> tuple[Any, Any, Any, Any]:
    """(tau, pi_hat', w, u) of the controller at one state and reference sample r = (q_d, q_d', q_d'')."""
    _, _, v0, a0, sigma = tracking_errors(q, qd, r[0], r[1], r[2], s.lam)
    Ym = Y(q, qd, v0, a0)
    if s.ctrl.kind == "adaptive":
        tau, rate = adaptive_law(Ym, sigma, pi_hat, s.kd, s.kpi, s.pi_lo, s.pi_hi, ops, s.ctrl.sign)
        return tau, rate, None, None
    tau, u, w = robust_law(Ym, sigma, s.pi0, s.rho, s.eps, s.kd, s.ctrl.norm_bound, ops, s.ctrl.sign)
    return tau, None, w, u


def _friction(s: _Setup, ops: Any, tau: Any, qd: Any) -> Any:
    tanh = ca.tanh if ops is CASADI else np.tanh
    return -s.friction * ops.fabs(tau) * tanh(qd / s.friction_speed)


def _lyapunov(s: _Setup, ops: Any, H: Any, q: Any, qd: Any, pi_hat: Any, r: tuple) -> Any:
    """V = 1/2 sigma^T H sigma + e^T Lambda K_D e (+ 1/2 (pi_hat - pi)^T K_pi (pi_hat - pi))."""
    e, _, _, _, sigma = tracking_errors(q, qd, r[0], r[1], r[2], s.lam)
    tr = ops.transpose
    V = 0.5 * ops.matmul(tr(sigma), ops.matmul(H, sigma)) + ops.matmul(tr(e), s.lam * s.kd * e)
    if pi_hat is not None:
        d = pi_hat - s.plant_pi
        V = V + 0.5 * ops.matmul(tr(d), s.kpi * d)
    return V


def _step_function(s: _Setup, dt: float, sampled: bool) -> ca.Function:
    """One closed-loop RK4 step as a CasADi Function.

    Inputs: z (state (q, q', [pi_hat]) and, when sampled, the held torque and rate), the reference
    at t, t + dt/2, t + dt (9n), the disturbance torque at the same times (3n), the sample flag.
    Outputs: z at t + dt, then tau, V, w, u at t (w, u zero for the adaptive law)."""
    m, n, p = s.model, s.model.n, s.model.n_params
    Yf, FD, Hf = s.regressor, m.backend.function("forward_dynamics"), m.backend.function("H")
    adaptive = s.ctrl.kind == "adaptive"
    nx = 2 * n + (p if adaptive else 0)
    nz = nx + ((n + p) if sampled else 0)
    z = ca.SX.sym("z", nz)
    ref = ca.SX.sym("ref", 9 * n)
    dist = ca.SX.sym("dist", 3 * n)
    flag = ca.SX.sym("sample")
    refs = [tuple(ref[3 * n * j + n * i : 3 * n * j + n * (i + 1)] for i in range(3)) for j in range(3)]
    dists = [dist[n * j : n * (j + 1)] for j in range(3)]
    plant_pi = ca.DM(s.plant_pi)

    def split(x: Any) -> tuple[Any, Any, Any]:
        return x[:n], x[n : 2 * n], (x[2 * n : nx] if adaptive else None)

    def rhs(x: Any, j: int, held: tuple | None) -> tuple[Any, Any]:
        q, qd, ph = split(x)
        if held is None:
            tau, rate, _, _ = _control(s, CASADI, Yf, q, qd, ph, refs[j])
        else:
            tau, rate = held
        torque = tau + _friction(s, CASADI, tau, qd) + dists[j]
        parts = [qd, FD(q, qd, torque, plant_pi)]
        if adaptive:
            parts.append(rate)
        return ca.vertcat(*parts), tau

    x = z[:nx]
    q0, qd0, ph0 = split(x)
    tau_c, rate_c, w, u = _control(s, CASADI, Yf, q0, qd0, ph0, refs[0])
    held = None
    if sampled:
        tau_h = ca.if_else(flag, tau_c, z[nx : nx + n])
        rate_h = ca.if_else(flag, rate_c, z[nx + n :]) if adaptive else ca.DM.zeros(p)
        held = (tau_h, rate_h if adaptive else None)
    k1, tau0 = rhs(x, 0, held)
    k2, _ = rhs(x + dt / 2 * k1, 1, held)
    k3, _ = rhs(x + dt / 2 * k2, 1, held)
    k4, _ = rhs(x + dt * k3, 2, held)
    x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    if adaptive and s.pi_lo is not None:
        # A bound reached inside a step: RK4's later stages would carry the estimate past it by
        # O(dt); clamping puts it where the projected flow stops it, so the error stays O(dt^2).
        ph_next = ca.fmin(ca.fmax(x_next[2 * n :], ca.DM(s.pi_lo)), ca.DM(s.pi_hi))
        x_next = ca.vertcat(x_next[: 2 * n], ph_next)
    z_next = ca.vertcat(x_next, held[0], held[1] if adaptive else ca.DM.zeros(p)) if sampled else x_next
    V = _lyapunov(s, CASADI, Hf(q0, plant_pi), q0, qd0, ph0, refs[0])
    zero = ca.DM.zeros(p)
    return ca.Function(
        "closed_loop_step",
        [z, ref, dist, flag],
        [z_next, tau0, V, zero if w is None else w, zero if u is None else u],
        ["z", "ref", "dist", "sample"],
        ["z_next", "tau", "V", "w", "u"],
    )


def reference_times(duration: float, dt: float) -> tuple[int, Array]:
    """(number of steps N, the RK4 grid t_j = j dt / 2, j = 0..2N)."""
    if not (dt > 0 and duration > 0):
        raise ValueError(f"dt, duration: expected positive seconds, got {dt!r}, {duration!r}")
    steps = int(round(duration / dt))
    if abs(steps * dt - duration) > 1e-9 * duration or steps < 1:
        raise ValueError(f"duration: {duration!r} s is not a whole number of steps dt = {dt!r} s")
    return steps, np.arange(2 * steps + 1) * (dt / 2)


def simulate(
    model: Model,
    path: Path | JointReference,
    controller: Controller,
    plant: str | ArrayLike = "table2",
    duration: float = 3.0,
    dt: float = 1e-4,
    law: QuinticTimeLaw | None = None,
    control_rate: float | None = None,
    disturbances: Disturbances | None = None,
    regressor: Any = None,
    error_bound: float = ERROR_BOUND,
    engine: str = "casadi",
    progress: Callable[[float], None] | None = None,
    q0: ArrayLike | None = None,
    qd0: ArrayLike | None = None,
) -> SimulationLog:
    """Run ``controller`` on ``model`` along ``path`` (or a :class:`JointReference` computed on
    :func:`reference_times`) for ``duration`` seconds and return the log.

    ``plant``: the true parameters (set name or vector). ``regressor``: the controller's Y, a
    CasADi Function (q, qd, v, a) -> n x p; by default the model's own. ``q0``, ``qd0``: initial
    state (default: on the reference, at rest). Raises :class:`SimulationDiverged` (with the log
    so far) when the state becomes non-finite or some |e_i| exceeds ``error_bound`` rad."""
    n = model.n
    dist = disturbances or Disturbances()
    s = _setup(model, controller, plant, dist, regressor)
    steps, grid = reference_times(duration, dt)
    if isinstance(path, JointReference):
        ref = path
        if len(ref.t) != len(grid) or not np.allclose(ref.t, grid, rtol=0, atol=1e-12):
            raise ValueError("path: the JointReference is not on this run's grid (see reference_times)")
        path_name = "reference"
    else:
        ref = joint_reference(model, path, grid, law)
        path_name = path.name
    hold = 1
    if control_rate is not None:
        period = 1.0 / float(control_rate)
        hold = int(round(period / dt))
        if hold < 1 or abs(hold * dt - period) > 1e-9 * period:
            raise ValueError(
                f"control_rate: {control_rate!r} Hz is not a whole number of steps dt = {dt!r} s"
            )
    d = np.zeros((len(grid), n))
    if dist.torque is not None:
        d = np.asarray(dist.torque(grid), dtype=float).reshape(len(grid), n)
    x0 = np.concatenate(
        [
            ref.q[0] if q0 is None else as_vector(q0, n, "q0"),
            np.zeros(n) if qd0 is None else as_vector(qd0, n, "qd0"),
        ]
        + ([s.pi_hat0] if s.pi_hat0 is not None else [])
    )
    run = _run_casadi if engine == "casadi" else _run_python if engine == "python" else None
    if run is None:
        raise ValueError(f"engine {engine!r}: expected 'casadi' or 'python'")
    if engine == "casadi" and not (
        hasattr(model.backend, "function") and isinstance(s.regressor, ca.Function)
    ):
        raise ValueError(
            f"engine 'casadi' composes CasADi Functions; the {model.backend.name!r} backend has "
            "none: use engine='python'"
        )
    t = grid[::2]
    X, tau, V, w, u, bad = run(s, dt, steps, ref, d, hold, x0, error_bound, progress)
    k = len(X)
    log = SimulationLog(
        system=model.name,
        controller=controller.kind,
        path=path_name,
        dt=dt,
        t=t[:k],
        q=X[:, :n],
        qd=X[:, n : 2 * n],
        q_des=ref.q[::2][:k],
        qd_des=ref.qd[::2][:k],
        qdd_des=ref.qdd[::2][:k],
        tau=tau,
        V=V,
        pi_hat=X[:, 2 * n :] if s.ctrl.kind == "adaptive" else None,
        w=w if s.ctrl.kind == "robust" else None,
        u=u if s.ctrl.kind == "robust" else None,
    )
    log.tau_arms = _distribute(model, log)
    if bad is not None:
        log.message = bad[2]
        raise SimulationDiverged(bad[2], bad[1], log)
    return log


def _first_bad(s: _Setup, X: Array, q_des: Array, bound: float) -> tuple[int, str] | None:
    """Index and reason of the first row of states that is non-finite or out of the error bound."""
    n = s.model.n
    finite = np.all(np.isfinite(X), axis=1)
    with np.errstate(invalid="ignore"):
        err = np.abs(q_des - X[:, :n])
        over = np.any(err > bound, axis=1)
    bad = ~finite | over
    if not np.any(bad):
        return None
    k = int(np.argmax(bad))
    if not finite[k]:
        return k, "the state became non-finite"
    j = int(np.argmax(err[k]))
    return k, f"|e_{j + 1}| = {err[k, j]:.3g} rad exceeds the error bound {bound:g} rad"


def _stopped(s: _Setup, k: int, dt: float, reason: str) -> tuple[int, float, str]:
    """(index of the first bad state, its time, the message)."""
    t = k * dt
    return k, t, f"{s.model.name}/{s.ctrl.kind}: simulation stopped at t = {t:.4f} s: {reason}"


def _run_casadi(
    s: _Setup,
    dt: float,
    steps: int,
    ref: JointReference,
    d: Array,
    hold: int,
    x0: Array,
    bound: float,
    progress: Callable[[float], None] | None,
) -> tuple[Array, Array, Array, Array, Array, tuple[int, float, str] | None]:
    n, p = s.model.n, s.model.n_params
    sampled = hold > 1
    step = _step_function(s, dt, sampled)
    nx = len(x0)
    # Per step k: the reference and disturbance at t_k, t_k + dt/2, t_k + dt (grid rows 2k, 2k+1, 2k+2).
    R = np.hstack([ref.q, ref.qd, ref.qdd])  # (2N+1, 3n)
    refs = np.hstack([R[0:-1:2], R[1::2], R[2::2]])  # (N, 9n)
    dists = np.hstack([d[0:-1:2], d[1::2], d[2::2]])
    flags = (np.arange(steps) % hold == 0).astype(float)
    chunk = min(CHUNK, steps)
    fold = step.mapaccum("closed_loop", chunk, [0], [0])
    z = np.concatenate([x0, np.zeros(n + p)]) if sampled else x0
    states = [x0[None, :]]
    taus, Vs, ws, us = [], [], [], []
    bad = None
    for start in range(0, steps, chunk):
        stop = min(start + chunk, steps)
        pad = chunk - (stop - start)
        cols = [np.pad(a[start:stop], ((0, pad), (0, 0)), mode="edge").T for a in (refs, dists)]
        fl = np.pad(flags[start:stop], (0, pad), mode="edge")[None, :]
        Z, tau, V, w, u = (np.asarray(o.full()) for o in fold(z, cols[0], cols[1], fl))
        keep = stop - start
        Z = Z[:, :keep].T
        states.append(Z[:, :nx])
        (
            taus.append(tau[:, :keep].T),
            Vs.append(V[0, :keep]),
            ws.append(w[:, :keep].T),
            us.append(u[:, :keep].T),
        )
        found = _first_bad(s, Z[:, :nx], ref.q[2 * (start + 1) : 2 * stop + 1 : 2], bound)
        if found is not None:
            k = start + 1 + found[0]  # index of the first bad state on the step grid
            bad = _stopped(s, k, dt, found[1])
            break
        z = Z[-1]
        if progress is not None:
            progress(stop / steps)
    X = np.vstack(states)
    tau, V, w, u = (np.vstack(a) if a[0].ndim == 2 else np.concatenate(a) for a in (taus, Vs, ws, us))
    if bad is not None:
        k = bad[0]
        return X[:k], tau[:k], V[:k], w[:k], u[:k], bad
    # The outputs at the final time come from one more evaluation of the step at t_N.
    last = np.concatenate([R[-1]] * 3)
    _, tau_N, V_N, w_N, u_N = step(
        np.concatenate([X[-1], z[nx:]]) if sampled else X[-1], last, np.tile(d[-1], 3), 1.0
    )
    tau = np.vstack([tau, np.asarray(tau_N.full()).T])
    V = np.concatenate([V, np.asarray(V_N.full()).ravel()])
    w = np.vstack([w, np.asarray(w_N.full()).T])
    u = np.vstack([u, np.asarray(u_N.full()).T])
    if sampled:
        tau[-1] = tau[-2]  # the held torque, not a new sample
    return X, tau, V, w, u, None


def _run_python(
    s: _Setup,
    dt: float,
    steps: int,
    ref: JointReference,
    d: Array,
    hold: int,
    x0: Array,
    bound: float,
    progress: Callable[[float], None] | None,
) -> tuple[Array, Array, Array, Array, Array, tuple[int, float, str] | None]:
    """The reference loop: numeric calls only, no composed graph."""
    m, n, p = s.model, s.model.n, s.model.n_params
    adaptive = s.ctrl.kind == "adaptive"
    Yf = s.regressor

    def regress(q: Array, qd: Array, v: Array, a: Array) -> Array:
        out = Yf(q, qd, v, a)
        return np.asarray(out.full() if hasattr(out, "full") else out, dtype=float)

    def r(j: int) -> tuple[Array, Array, Array]:
        return ref.q[j], ref.qd[j], ref.qdd[j]

    def control(x: Array, j: int) -> tuple[Array, Array | None, Array | None, Array | None]:
        return _control(s, NUMPY, regress, x[:n], x[n : 2 * n], x[2 * n :] if adaptive else None, r(j))

    def rhs(x: Array, j: int, held: tuple | None) -> tuple[Array, Array]:
        q, qd = x[:n], x[n : 2 * n]
        tau, rate = held if held is not None else control(x, j)[:2]
        torque = tau + _friction(s, NUMPY, tau, qd) + d[j]
        qdd = m.forward_dynamics(q, qd, torque, s.plant_pi)
        return np.concatenate([qd, qdd] + ([rate] if adaptive else [])), tau

    def outputs(x: Array, j: int) -> tuple[float, Array, Array]:
        _, _, w, u = control(x, j)
        ph = x[2 * n :] if adaptive else None
        V = _lyapunov(s, NUMPY, m.H(x[:n], s.plant_pi), x[:n], x[n : 2 * n], ph, r(j))
        zero = np.zeros(p)
        return float(V), zero if w is None else w, zero if u is None else u

    x = x0.copy()
    X, taus, Vs, ws, us = [x0], [], [], [], []
    held = None
    for k in range(steps):
        j = 2 * k
        if hold > 1 and k % hold == 0:
            tau_c, rate_c = control(x, j)[:2]
            held = (tau_c, rate_c)
        k1, tau0 = rhs(x, j, held)
        k2, _ = rhs(x + dt / 2 * k1, j + 1, held)
        k3, _ = rhs(x + dt / 2 * k2, j + 1, held)
        k4, _ = rhs(x + dt * k3, j + 2, held)
        V, w, u = outputs(x, j)
        taus.append(tau0), Vs.append(V), ws.append(w), us.append(u)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if adaptive and s.pi_lo is not None:
            x[2 * n :] = np.clip(x[2 * n :], s.pi_lo, s.pi_hi)
        found = _first_bad(s, x[None, :], ref.q[j + 2][None, :], bound)
        if found is not None:
            return (
                np.array(X),
                np.array(taus),
                np.array(Vs),
                np.array(ws),
                np.array(us),
                _stopped(s, k + 1, dt, found[1]),
            )
        X.append(x)
        if progress is not None and (k + 1) % CHUNK == 0:
            progress((k + 1) / steps)
    tau_N = held[0] if held is not None else control(x, 2 * steps)[0]
    V, w, u = outputs(x, 2 * steps)
    taus.append(tau_N), Vs.append(V), ws.append(w), us.append(u)
    return np.array(X), np.array(taus), np.array(Vs), np.array(ws), np.array(us), None


def _distribute(model: Model, log: SimulationLog) -> Array | None:
    """Per-arm joint torques (arm 1's joints, then arm 2's, ...) of a cooperative system: the split
    of Model.distribute, P = W (W^T W)^-1 tau with q_i' = W_i q', evaluated for all steps at once."""
    if not getattr(model, "is_cooperative", False) or len(log.t) == 0:
        return None
    function = getattr(model.backend, "function", None)
    if function is None:  # a backend without composable functions: one call per step
        return np.array(
            [np.concatenate(model.distribute(q, qd, tau)) for q, qd, tau in zip(log.q, log.qd, log.tau)]
        )
    steps, n = len(log.t), model.n
    W = np.asarray(function("constraint_map").map(steps)(log.q.T).full())
    W = W.reshape(W.shape[0], steps, n).transpose(1, 0, 2)  # (steps, sum of arm joints, n)
    WtW = np.einsum("kij,kil->kjl", W, W)
    return np.einsum("kij,kj->ki", W, np.linalg.solve(WtW, log.tau[:, :, None])[:, :, 0])
