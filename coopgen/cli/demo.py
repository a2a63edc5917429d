"""``coopgen demo two-arms --out DIR``: two real arms carry a box along a pose path (a lift, a turn
of 90 degrees about the vertical, a set-down) under the adaptive, the robust and the computed-torque
law in object space, on coopgen's own plant and on MuJoCo; writes the logs, figures and a results
table (``coopgen.objectspace.demo``)."""

from __future__ import annotations

import argparse
import sys
import time

from ..model import BACKENDS, fastest_backend
from ..objectspace.demo import PLANTS, run_demo
from .arguments import output_folder, positive

DEMOS = ("two-arms",)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="two real arms carry a box: object-space control", description=__doc__)
    p.add_argument("name", choices=DEMOS, help="the demo")
    p.add_argument("--out", type=output_folder, required=True, help="the folder to write into")
    p.add_argument("--system", default="two-panda", help="the cell (default: %(default)s; or two-ur5)")
    p.add_argument("--plant", choices=(*PLANTS, "both"), default="both", help="default: %(default)s")
    p.add_argument("--duration", type=positive, default=None, help="s (default: the path and one second)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures (no matplotlib needed)")
    p.add_argument(
        "--backend", choices=BACKENDS, default=fastest_backend(),
        help="the cell's backend: on c the own-plant runs are whole runs in C (the cell's C is compiled "
        "once, about a minute, then cached); default: %(default)s",
    )  # fmt: skip
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    plants = PLANTS if args.plant == "both" else (args.plant,)
    run_demo(
        args.out, args.system, plants, args.duration, not args.no_plots,
        log=lambda line: print(line, file=sys.stderr), backend=args.backend,
    )  # fmt: skip
    print((args.out / "results.md").read_text())
    print(f"wrote {args.out}/ in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
