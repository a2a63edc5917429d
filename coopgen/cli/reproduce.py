"""``coopgen reproduce``: the paper's Figs. 2-7, every controller on the line and the semicircle."""

from __future__ import annotations

import argparse
import sys
import time

from ..model import BACKENDS, fastest_backend
from ..paper.reproduce import reproduce
from .arguments import output_folder, positive


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="the paper's Figs. 2-7: every controller on the line and the semicircle",
        description="Run (line, semicircle) x (adaptive, robust, computed torque) and write the figures, "
        "results.json and results.md.",
    )
    p.add_argument("--out", type=output_folder, default="results", help="folder (default: %(default)s)")
    p.add_argument("--system", default="paper", help="generated system (default: %(default)s)")
    p.add_argument("--dt", type=positive, default=1e-4, help="RK4 step, s (default: %(default)s)")
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default=fastest_backend(),
        help="the model's backend (runs are in C on either)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures (no matplotlib needed)")
    p.add_argument(
        "--logs", action="store_true", help="also write each run's log (log_<path>_<controller>.npz)"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    results = reproduce(
        args.out, system=args.system, dt=args.dt, plots=not args.no_plots, save_logs=args.logs,
        backend=args.backend,
    )  # fmt: skip
    print((args.out / "results.md").read_text())
    held = sum(c["holds"] for c in results["claims"])
    elapsed = time.perf_counter() - t0
    claims = len(results["claims"])
    print(f"{held} of {claims} claims hold; wrote {args.out}/ in {elapsed:.1f} s", file=sys.stderr)
    return 0
