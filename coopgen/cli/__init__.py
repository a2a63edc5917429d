"""``coopgen``: the command line. Each subcommand is one module with ``add_parser`` and ``run``; a
user error ends the command with one line on stderr and exit status 2, never a traceback."""

from __future__ import annotations

import argparse
import sys

from .. import __version__
from . import demo, derive, import_urdf, info, reproduce, simulate

COMMANDS = (info, derive, import_urdf, simulate, reproduce, demo)
EXIT_USAGE = 2  # bad input: the message names the field and the value


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="coopgen", description="Verified dynamics, regressors and controllers")
    top.add_argument("--version", action="version", version=f"coopgen {__version__}")
    sub = top.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except ValueError as exc:  # every refusal of bad input is a ValueError naming what was wrong
        print(f"coopgen {args.command}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # the reader went away (`coopgen info X | head`): nothing to report
        sys.stderr.close()
        return 0
