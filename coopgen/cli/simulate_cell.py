"""``coopgen simulate`` of a cell scenario (``kind = "cell"``, ``coopgen.scenario.cell``): one law
carrying the cell's object along its pose path, on the cell's own model or on MuJoCo. Prints the
run's figures; ``--out`` writes the report (``coopgen.report.cell``)."""

from __future__ import annotations

import argparse
import json
import sys

from ..scenario import Scenario
from ..scenario.build import load_system
from ..scenario.cell import run_cell_scenario
from ..sim import ProgressBar

EXIT_STOPPED = 2  # the run left the workspace or became non-finite


def run_cell(args: argparse.Namespace, sc: Scenario) -> int:
    if args.backend == "c":
        print(
            f"coopgen simulate: {sc.data['system']} on the C backend (a cell's C is compiled once, about "
            "a minute, then cached)",
            file=sys.stderr,
        )
    model = load_system(sc, args.backend)
    plant = sc.table("plant").get("kind", "own")
    label = f"{model.name} {sc.table('path')['kind']} {sc.controller} ({plant} plant)"
    try:
        result = run_cell_scenario(sc, model, engine=args.engine, progress=ProgressBar(label))
    except FloatingPointError as exc:
        print(f"coopgen simulate: {exc}", file=sys.stderr)
        return EXIT_STOPPED
    print(json.dumps({label: result.log.metrics()}, indent=2))
    if args.out is not None:
        from ..report.cell import write_cell_report

        try:
            write_cell_report(result, args.out, plot=args.plot)
        except RuntimeError as exc:  # no matplotlib: everything but the figures
            print(f"coopgen simulate: figures skipped: {exc}", file=sys.stderr)
            write_cell_report(result, args.out, plot=False)
    return 0
