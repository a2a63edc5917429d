"""``coopgen simulate``: one controller on one path, with the paper's gains unless overridden."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from ..control import CONTROLLERS
from ..model import BACKENDS, available_models, fastest_backend, load_model
from ..paper.scenario import paper_controller, paper_path
from ..sim import ERROR_BOUND, Disturbances, ProgressBar, SimulationDiverged, SimulationLog, simulate
from ..tasks.paths import QuinticTimeLaw, WaypointPath

EXIT_STOPPED = 2  # the run diverged or the path was rejected


def numbers(text: str) -> list[float]:
    try:
        return [float(x) for x in text.replace(";", ",").split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def waypoints(text: str) -> np.ndarray:
    try:
        pts = [[float(x) for x in point.split(",")] for point in text.split(";") if point.strip()]
        return np.array(pts, dtype=float)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'x,y,z; x,y,z; ...' in metres, got {text!r}") from None


def _default_system() -> str:
    models = available_models()
    return (
        "paper" if "paper" in models or not models else ("paper-arm" if "paper-arm" in models else models[0])
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    sim = sub.add_parser(
        "simulate",
        help="simulate one controller on one path",
        description="Simulate a controller on a path with the paper's gains (overridable). Prints the "
        "figures of results.json for the run; --out writes the log.",
    )
    sim.add_argument("--system", default=_default_system(), help="generated system (default: %(default)s)")
    sim.add_argument("--controller", choices=sorted(CONTROLLERS), default="adaptive")
    sim.add_argument("--path", choices=("line", "semicircle"), default="line")
    sim.add_argument(
        "--waypoints", type=waypoints, help="a path through 'x,y,z; x,y,z; ...' (m), instead of --path"
    )
    sim.add_argument("--out", type=Path, help="folder for log.npz and summary.json")
    sim.add_argument("--duration", type=float, default=3.0, help="s (default: %(default)s)")
    sim.add_argument("--dt", type=float, default=1e-4, help="RK4 step, s (default: %(default)s)")
    sim.add_argument("--T", type=float, default=2.0, help="duration of the motion, s (default: %(default)s)")
    sim.add_argument("--plant", default="table2", help="true parameters: a set name or numbers")
    sim.add_argument("--control-rate", type=float, help="sampled control at this rate (Hz), zero-order hold")
    sim.add_argument("--friction", type=float, default=0.0, help="joint friction, %% of the commanded torque")
    sim.add_argument("--payload", type=float, default=0.0, help="extra object mass, kg")
    sim.add_argument(
        "--torque-disturbance",
        type=numbers,
        metavar="AMP[,HZ]",
        help="d(t) = AMP sin(2 pi HZ t) N m on every joint",
    )
    sim.add_argument("--lam", type=numbers, help="override Lambda's diagonal")
    sim.add_argument("--kd", type=numbers, help="override K_D's diagonal")
    sim.add_argument("--no-projection", action="store_true", help="adaptive: no box [table2, table3]")
    sim.add_argument("--norm-bound", action="store_true", help="robust: Eq. 27 instead of Eq. 30")
    sim.add_argument("--error-bound", type=float, default=None, help="stop when some |e_i| exceeds this, rad")
    sim.add_argument("--backend", choices=BACKENDS, default=fastest_backend(), help="the model's backend")
    sim.add_argument("--engine", default="auto", help="auto (the C when it can), c, casadi or python")
    sim.set_defaults(run=run)


def _disturbances(args: argparse.Namespace, n: int) -> Disturbances:
    torque = None
    if args.torque_disturbance:
        amp = args.torque_disturbance[0]
        hz = args.torque_disturbance[1] if len(args.torque_disturbance) > 1 else 1.0

        def torque(t: np.ndarray) -> np.ndarray:
            return np.repeat((amp * np.sin(2 * np.pi * hz * t))[:, None], n, axis=1)

    return Disturbances(friction_percent=args.friction, payload_mass=args.payload, torque=torque)


def run(args: argparse.Namespace) -> int:
    model = load_model(args.system, backend=args.backend)
    ctrl = paper_controller(model, args.controller, args.path, not args.no_projection, args.norm_bound)
    if args.lam is not None:
        ctrl = dataclasses.replace(ctrl, lam=args.lam)
    if args.kd is not None:
        ctrl = dataclasses.replace(ctrl, kd=args.kd)
    try:
        plant: str | list[float] = args.plant if args.plant in model.param_sets else numbers(args.plant)
    except argparse.ArgumentTypeError as exc:
        raise ValueError(
            f"--plant: not a parameter set of {model.name!r} ({sorted(model.param_sets)}); {exc}"
        ) from None
    path = WaypointPath(args.waypoints) if args.waypoints is not None else paper_path(args.path)
    label = f"{model.name} {path.name} {args.controller}"
    try:
        log = simulate(
            model,
            path,
            ctrl,
            plant=plant,
            duration=args.duration,
            dt=args.dt,
            law=QuinticTimeLaw(args.T),
            control_rate=args.control_rate,
            disturbances=_disturbances(args, model.n),
            error_bound=ERROR_BOUND if args.error_bound is None else args.error_bound,
            progress=ProgressBar(label),
            engine=args.engine,
        )
    except SimulationDiverged as exc:
        print(f"coopgen simulate: {exc}", file=sys.stderr)
        if args.out is not None:
            write(args.out, exc.log, args)
            end = exc.log.t[-1] if len(exc.log.t) else 0.0
            print(f"the log up to t = {end:.4f} s is in {args.out}", file=sys.stderr)
        return EXIT_STOPPED
    print(json.dumps({label: log.metrics()}, indent=2))
    if args.out is not None:
        write(args.out, log, args)
    return 0


def write(out: Path, log: SimulationLog, args: argparse.Namespace) -> None:
    out.mkdir(parents=True, exist_ok=True)
    log.save(out / "log.npz")
    summary = {
        "system": log.system,
        "controller": log.controller,
        "path": log.path,
        "dt": log.dt,
        "t_end": float(log.t[-1]) if len(log.t) else 0.0,
        "complete": not log.message,
        "message": log.message,
        "metrics": log.metrics() if len(log.t) else None,
        "arguments": {
            k: (v.tolist() if isinstance(v, np.ndarray) else str(v) if isinstance(v, Path) else v)
            for k, v in vars(args).items()
            if k != "run"
        },
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
