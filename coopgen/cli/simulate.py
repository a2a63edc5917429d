"""``coopgen simulate [SCENARIO] [--set key=value ...]``: one closed-loop run of a scenario file, or
of a system's default scenario (``--system NAME_OR_PATH``); the other flags override its fields.

Tool points, in a scenario and in ``--waypoints``, are of the first arm's tool in that arm's base
frame, metres (the frame of ``Model.tool_position``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..control import CONTROLLERS
from ..errors import InputError
from ..model import BACKENDS, available_models, fastest_backend, load_model
from ..scenario import Scenario, ScenarioRun, default_scenario, prepare, run_scenario
from ..sim import ERROR_BOUND, ProgressBar, SimulationDiverged, SimulationFailed, SimulationLog
from .arguments import non_negative, numbers, output_folder, percent, positive, positive_or_inf, waypoints
from .simulate_cell import run_cell
from .simulate_flags import cell_flag_values, flag_values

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
        help="simulate a scenario: one controller on one path",
        description="Run a scenario file, or the default scenario of --system (the paper's case for the "
        "paper's systems, defaults computed from the model otherwise). --set and the other flags override "
        "its fields. Prints the run's figures; --out writes the log (npz, CSV with the tool pose), "
        "summary.json, results.md and, with --plot, the figures.",
    )
    sim.add_argument("scenario", nargs="?", type=Path, help="a scenario TOML file")
    sim.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="override a field, e.g. --set adaptive.kd=[10,10,5] --set path.T=3 (TOML; empty removes)",
    )  # fmt: skip
    sim.add_argument("--system", help=f"a generated system, by name or folder (default: {_default_system()})")
    sim.add_argument("--controller", choices=sorted(CONTROLLERS))
    sim.add_argument("--path", choices=("line", "semicircle"), help="the default task's shape")
    sim.add_argument("--waypoints", type=waypoints, help=f"a path through 'x,y,z; x,y,z; ...' ({FRAME})")
    sim.add_argument("--out", type=output_folder, help="folder for the log, summary.json and results.md")
    sim.add_argument("--plot", action="store_true", help="with --out: also write the figures (PNG)")
    sim.add_argument("--save-scenario", type=Path, metavar="FILE", help="write the scenario that runs")
    sim.add_argument("--duration", type=positive, help="s")
    sim.add_argument("--dt", type=positive, help="RK4 step, s")
    sim.add_argument("--T", type=positive, help="duration of the motion, s")
    sim.add_argument("--plant", help="true parameters: a set name or numbers")
    sim.add_argument("--control-rate", type=positive, help="sampled control (Hz), zero-order hold")
    sim.add_argument("--friction", type=percent, help="joint friction, %% of the commanded torque")
    sim.add_argument("--payload", type=non_negative, help="extra object mass, kg")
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
    sim.add_argument("--saturate", action="store_true", help="clip the torque to the joints' effort limits")
    sim.add_argument(
        "--error-bound",
        type=positive_or_inf,
        help=f"stop when some |e_i| exceeds this, rad (default: {ERROR_BOUND})",
    )
    sim.add_argument("--backend", choices=BACKENDS, default=fastest_backend(), help="the model's backend")
    sim.add_argument("--engine", default="auto", help="auto (the C when it can), c, casadi or python")
    sim.set_defaults(run=run)


def scenario_of(args: argparse.Namespace) -> Scenario:
    """The scenario the arguments describe: the file (or the system's default), then the flags,
    then ``--set``."""
    if args.scenario is not None:
        if args.system is not None:
            raise InputError("--system: the scenario file names its system; change it with --set system=...")
        sc = Scenario.load(args.scenario)
    else:
        sc = default_scenario(_load_default_system(args.system or _default_system()), args.path)
    if args.torque_disturbance and len(args.torque_disturbance) > 2:
        raise InputError(f"--torque-disturbance: expected AMP or AMP,HZ, got {args.torque_disturbance}")
    flags = cell_flag_values(args, sc) if sc.data.get("kind") == "cell" else flag_values(args, sc)
    sc = sc.with_values(flags, source="the command line")
    return sc.with_values(args.set) if args.set else sc


def _load_default_system(system: str) -> Any:
    """The system by name or folder; a shipped cell not derived yet is named with the commands that
    derive and run it (cells are derived on demand, not shipped in generated/)."""
    try:
        return load_model(system)
    except ValueError as exc:
        from ..objectspace.demo import shipped_cell

        description = shipped_cell(system)
        if description is None:
            raise
        raise InputError(
            f"{exc}; it is a shipped cell: derive it first, `coopgen derive {description} --out cells`, "
            f"then `coopgen simulate cells/{system}/scenario.toml` (or run `coopgen demo two-arms "
            f"--system {system}`)"
        ) from None


def run(args: argparse.Namespace) -> int:
    sc = scenario_of(args)
    if args.save_scenario is not None:
        sc.save(args.save_scenario)
    if sc.data.get("kind") == "cell":
        return run_cell(args, sc)
    model, reference = prepare(sc, backend=args.backend)  # a path the arm cannot follow is refused here
    label = f"{model.name} {sc.table('path')['kind']} {sc.controller}"
    try:
        result = run_scenario(
            sc, progress=ProgressBar(label), engine=args.engine, model=model, reference=reference
        )
    except SimulationDiverged as exc:
        where = ""
        if args.out is not None:
            _write(ScenarioRun(sc, model, reference, exc.log, list(getattr(reference, "notes", []))), args)
            where = f"; the log up to t = {_end(exc.log):.4f} s is in {args.out}"
        print(f"coopgen simulate: {exc}{where}", file=sys.stderr)
        return EXIT_STOPPED
    except SimulationFailed as exc:  # an internal error: keep what was computed, then report it
        if args.out is not None:
            _write(ScenarioRun(sc, model, reference, exc.log, list(getattr(reference, "notes", []))), args)
            exc.add_note(f"the log up to t = {_end(exc.log):.4f} s is in {args.out}")
        raise
    for note in result.notes:
        print(f"coopgen simulate: {note}", file=sys.stderr)
    print(json.dumps({label: result.log.metrics()}, indent=2))
    if args.out is not None:
        _write(result, args)
    return 0


def _end(log: SimulationLog) -> float:
    return float(log.t[-1]) if len(log.t) else 0.0


def _write(result: ScenarioRun, args: argparse.Namespace) -> None:
    from ..report import write_report

    try:
        write_report(result, args.out, plot=args.plot)
    except RuntimeError as exc:  # no matplotlib: everything but the figures
        print(f"coopgen simulate: figures skipped: {exc}", file=sys.stderr)
        write_report(result, args.out, plot=False)
