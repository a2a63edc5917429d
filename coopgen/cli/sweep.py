"""``coopgen sweep``: ``coopgen simulate``'s scenario run many times, with the plant's true
parameters drawn from the Section VII box (or a TOML file of ranges) and optionally the gains on a
grid, on all cores (or a Dask cluster), into ``--out DIR``: runs.parquet (a row per run),
sweep.json and summary.png."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..model import BACKENDS, fastest_backend
from ..paper.scenario import CONTROLLERS
from ..sim import ERROR_BOUND
from ..sweep import SweepSpec, run_sweep
from ..sweep.executors import EXECUTORS
from .arguments import non_negative, numbers, percent, positive, positive_or_inf, waypoints


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a scenario many times: parameters from the Section VII box, gains on a grid",
        description=__doc__,
    )
    _run_flags(p)
    p.add_argument("--out", type=Path, required=True, help="folder for runs.parquet, sweep.json, summary.png")
    p.add_argument("--samples", type=int, default=100, help="parameter draws (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="of numpy's default generator (default: %(default)s)")
    p.add_argument(
        "--controllers",
        type=lambda s: tuple(x.strip() for x in s.split(",") if x.strip()),
        help=f"a comma-separated list of {', '.join(CONTROLLERS)} (default: --controller)",
    )
    p.add_argument(
        "--ranges", type=Path, help="TOML: [parameters] name = [low, high] (default: table2..table3)"
    )
    p.add_argument("--grid", type=Path, help="TOML: [gains] lam = [[...], ...], kd = ... (every combination)")
    p.add_argument("--executor", choices=EXECUTORS, default="local", help="local processes or a Dask cluster")
    p.add_argument("--scheduler", help="the Dask scheduler's address (with --executor dask)")
    p.add_argument("--workers", type=int, help="local processes (default: every core)")
    p.add_argument("--no-plots", action="store_true", help="skip summary.png")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def _run_flags(p: argparse.ArgumentParser) -> None:
    """What every run of the sweep shares: the flags of ``coopgen simulate``'s paper scenario."""
    d = SweepSpec()
    p.add_argument("--system", default=d.system, help="generated system (default: %(default)s)")
    p.add_argument("--controller", choices=CONTROLLERS, default=d.controllers[0])
    p.add_argument("--path", choices=("line", "semicircle"), default=d.path, help="(default: %(default)s)")
    p.add_argument("--waypoints", type=waypoints, help="a path through 'x,y,z; x,y,z; ...' (m)")
    p.add_argument("--duration", type=positive, default=d.duration, help="s (default: %(default)s)")
    p.add_argument("--dt", type=positive, default=d.dt, help="RK4 step, s (default: %(default)s)")
    p.add_argument("--T", type=positive, default=d.T, help="the motion's duration, s (default: %(default)s)")
    p.add_argument("--plant", help="the parameters not drawn: a set name or numbers")
    p.add_argument("--control-rate", type=positive, help="sampled control (Hz), zero-order hold")
    p.add_argument("--friction", type=percent, default=d.friction, help="joint friction, %% of the torque")
    p.add_argument("--payload", type=non_negative, default=d.payload, help="extra object mass, kg")
    p.add_argument("--torque-disturbance", type=numbers, metavar="AMP[,HZ]", help="AMP sin(2 pi HZ t) N m")
    p.add_argument("--lam", type=numbers, help="override Lambda's diagonal")
    p.add_argument("--kd", type=numbers, help="override K_D's diagonal")
    p.add_argument("--no-projection", action="store_true", help="adaptive: no projection box")
    p.add_argument("--norm-bound", action="store_true", help="robust: Eq. 27 instead of Eq. 30")
    p.add_argument("--error-bound", type=positive_or_inf, help=f"rad (default: {ERROR_BOUND})")
    p.add_argument("--backend", choices=BACKENDS, default=fastest_backend(), help="the model's backend")
    p.add_argument("--engine", default=d.engine, help="auto (the C when it can), c, casadi or python")


def run(args: argparse.Namespace) -> int:
    spec = SweepSpec(
        system=args.system,
        backend=args.backend,
        controllers=args.controllers or (args.controller,),
        path=args.path,
        waypoints=tuple(map(tuple, args.waypoints.tolist())) if args.waypoints is not None else None,
        duration=args.duration,
        dt=args.dt,
        T=args.T,
        control_rate=args.control_rate,
        friction=args.friction,
        payload=args.payload,
        torque_disturbance=tuple(args.torque_disturbance) if args.torque_disturbance else None,
        lam=tuple(args.lam) if args.lam is not None else None,
        kd=tuple(args.kd) if args.kd is not None else None,
        projection=not args.no_projection,
        norm_bound=args.norm_bound,
        error_bound=ERROR_BOUND if args.error_bound is None else args.error_bound,
        engine=args.engine,
    )
    summary = run_sweep(
        spec, args.out, args.samples, args.seed, args.plant, ranges=args.ranges, grid=args.grid,
        executor_name=args.executor, scheduler=args.scheduler, workers=args.workers,
        progress=not args.quiet, plot=not args.no_plots,
    )  # fmt: skip
    counts = ", ".join(f"{v} {k}" for k, v in summary["counts"].items())
    rate = summary["runs_per_second"]
    print(
        f"{summary['runs']} runs ({counts}) in {summary['seconds']:.1f} s, {rate} runs/s; wrote {args.out}/"
    )
    stopped = summary["counts"]["diverged"] + summary["counts"]["failed"]
    if stopped:
        print(f"{stopped} runs did not complete: their rows hold the reason", file=sys.stderr)
    return 0
