"""``coopgen simulate``: one controller on one task, with the paper's gains unless overridden.

Without ``--waypoints`` the task is the system's default (``coopgen.paper.scenario``): the
paper's line or semicircle between its positions 1 and 2 for "paper" and "paper-arm", a short
line near the nominal grasp for "facing", a short motion near a pose inside the workspace for the
others. Tool points, here and in ``--waypoints``, are of the first arm's tool in that arm's base
frame, metres (the frame of ``Model.tool_position``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from ..control import CONTROLLERS
from ..errors import InputError
from ..model import BACKENDS, Model, available_models, fastest_backend, load_model
from ..paper.scenario import Scenario, default_scenario, paper_controller, paper_path
from ..sim import (
    ERROR_BOUND,
    Disturbances,
    ProgressBar,
    SimulationDiverged,
    SimulationFailed,
    SimulationLog,
    reference_times,
    simulate,
)
from ..tasks import JointReference, QuinticTimeLaw, ToolPath, WaypointPath, joint_line_reference
from .arguments import non_negative, numbers, output_folder, percent, positive, positive_or_inf, waypoints

EXIT_STOPPED = 2  # the run diverged or the path was rejected
FRAME = "tool point of the first arm in that arm's base frame, m"


def _default_system() -> str:
    models = available_models()
    return (
        "paper" if "paper" in models or not models else ("paper-arm" if "paper-arm" in models else models[0])
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    sim = sub.add_parser(
        "simulate",
        help="simulate one controller on one task",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sim.add_argument("--system", default=_default_system(), help="generated system (default: %(default)s)")
    sim.add_argument("--controller", choices=sorted(CONTROLLERS), default="adaptive")
    sim.add_argument(
        "--path",
        choices=("line", "semicircle"),
        default="line",
        help="the default task's shape between its two points (default: %(default)s)",
    )
    sim.add_argument("--waypoints", type=waypoints, help=f"a path through 'x,y,z; x,y,z; ...' ({FRAME})")
    sim.add_argument("--out", type=output_folder, help="folder for log.npz and summary.json")
    sim.add_argument("--duration", type=positive, default=3.0, help="s (default: %(default)s)")
    sim.add_argument("--dt", type=positive, default=1e-4, help="RK4 step, s (default: %(default)s)")
    sim.add_argument(
        "--T", type=positive, default=2.0, help="duration of the motion, s (default: %(default)s)"
    )
    sim.add_argument("--plant", help="true parameters: a set name or numbers (default: the scenario's)")
    sim.add_argument(
        "--control-rate", type=positive, help="sampled control at this rate (Hz), zero-order hold"
    )
    sim.add_argument(
        "--friction", type=percent, default=0.0, help="joint friction, %% of the commanded torque"
    )
    sim.add_argument("--payload", type=non_negative, default=0.0, help="extra object mass, kg")
    sim.add_argument(
        "--torque-disturbance",
        type=numbers,
        metavar="AMP[,HZ]",
        help="d(t) = AMP sin(2 pi HZ t) N m on every joint",
    )
    sim.add_argument("--lam", type=numbers, help="override Lambda's diagonal")
    sim.add_argument("--kd", type=numbers, help="override K_D's diagonal")
    sim.add_argument("--no-projection", action="store_true", help="adaptive: no projection box")
    sim.add_argument("--norm-bound", action="store_true", help="robust: Eq. 27 instead of Eq. 30")
    sim.add_argument(
        "--error-bound",
        type=positive_or_inf,
        help=f"stop when some |e_i| exceeds this, rad (default: {ERROR_BOUND})",
    )
    sim.add_argument("--backend", choices=BACKENDS, default=fastest_backend(), help="the model's backend")
    sim.add_argument("--engine", default="auto", help="auto (the C when it can), c, casadi or python")
    sim.set_defaults(run=run)


def _disturbances(args: argparse.Namespace, n: int) -> Disturbances:
    torque = None
    if args.torque_disturbance:
        if len(args.torque_disturbance) > 2:
            raise InputError(f"--torque-disturbance: expected AMP or AMP,HZ, got {args.torque_disturbance}")
        amp = args.torque_disturbance[0]
        hz = args.torque_disturbance[1] if len(args.torque_disturbance) > 1 else 1.0

        def torque(t: np.ndarray) -> np.ndarray:
            return np.repeat((amp * np.sin(2 * np.pi * hz * t))[:, None], n, axis=1)

    return Disturbances(friction_percent=args.friction, payload_mass=args.payload, torque=torque)


def task(model: Model, scenario: Scenario, args: argparse.Namespace) -> ToolPath | JointReference:
    """What the run follows: the waypoints, else the scenario's task as a line or a semicircle."""
    if args.waypoints is not None:
        return WaypointPath(args.waypoints)
    if scenario.space == "tool":
        return paper_path(args.path, scenario.start, scenario.end)
    if args.path != "line":
        raise InputError(
            f"--path {args.path}: {model.name!r} has {model.n} joints, no 3-D tool path; its task is a "
            "line in joint space"
        )
    grid = reference_times(args.duration, args.dt)[1]
    return joint_line_reference(model, scenario.start, scenario.end, grid, QuinticTimeLaw(args.T))


def _plant(model: Model, scenario: Scenario, text: str | None) -> str | list[float]:
    if text is None:
        return scenario.plant if isinstance(scenario.plant, str) else list(scenario.plant)
    if text in model.param_sets:
        return text
    try:
        return numbers(text)
    except argparse.ArgumentTypeError as exc:
        raise InputError(
            f"--plant: not a parameter set of {model.name!r} ({sorted(model.param_sets)}); {exc}"
        ) from None


def run(args: argparse.Namespace) -> int:
    model = load_model(args.system, backend=args.backend)
    scenario = default_scenario(model)
    ctrl = paper_controller(
        model, args.controller, args.path, not args.no_projection, args.norm_bound, scenario=scenario
    )
    if args.lam is not None:
        ctrl = dataclasses.replace(ctrl, lam=args.lam)
    if args.kd is not None:
        ctrl = dataclasses.replace(ctrl, kd=args.kd)
    plant = _plant(model, scenario, args.plant)
    path = task(model, scenario, args)
    name = path.name if not isinstance(path, JointReference) else "joint-space line"
    label = f"{model.name} {name} {args.controller}"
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
        where = ""
        if args.out is not None:
            write(args.out, exc.log, args)
            where = f"; the log up to t = {_end(exc.log):.4f} s is in {args.out}"
        print(f"coopgen simulate: {exc}{where}", file=sys.stderr)
        return EXIT_STOPPED
    except SimulationFailed as exc:  # an internal error: keep what was computed, then report it
        if args.out is not None:
            write(args.out, exc.log, args)
            exc.add_note(f"the log up to t = {_end(exc.log):.4f} s is in {args.out}")
        raise
    print(json.dumps({label: log.metrics()}, indent=2))
    if args.out is not None:
        write(args.out, log, args)
    return 0


def _end(log: SimulationLog) -> float:
    return float(log.t[-1]) if len(log.t) else 0.0


def write(out: Path, log: SimulationLog, args: argparse.Namespace) -> None:
    out.mkdir(parents=True, exist_ok=True)
    log.save(out / "log.npz")
    summary = {
        "system": log.system,
        "controller": log.controller,
        "path": log.path,
        "dt": log.dt,
        "t_end": _end(log),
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
