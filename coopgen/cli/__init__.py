"""``coopgen``: the command line. Each subcommand is one module with ``add_parser`` and ``run``.

Every command ends with one line on stderr when it cannot finish: a user error (a bad value, a
refused input, a file that cannot be read or written) is one line naming what was wrong, exit
status 2; an internal error (any other exception) is one line naming it and the file its traceback
was written to, exit status 1. Never a traceback on the terminal.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import traceback
from typing import NoReturn

from .. import __version__
from . import demo, derive, import_urdf, info, reproduce, simulate, sweep

COMMANDS = (info, derive, import_urdf, simulate, reproduce, sweep, demo)
EXIT_USAGE = 2  # bad input: the message names the field and the value
EXIT_INTERNAL = 1  # a fault of coopgen: the message names the traceback file
EXIT_INTERRUPTED = 130  # Ctrl-C


class Parser(argparse.ArgumentParser):
    """argparse whose errors are one line (the usage is one ``--help`` away)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: {one_line(message)} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    top = Parser(prog="coopgen", description="Verified dynamics, regressors and controllers")
    top.add_argument("--version", action="version", version=f"coopgen {__version__}")
    sub = top.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return top


def one_line(text: object) -> str:
    """A message as one line (a multi-line one joined with ' / ')."""
    return " / ".join(line.strip() for line in str(text).splitlines() if line.strip())


def os_problem(exc: OSError) -> str:
    """An operating-system error as the user's problem: what could not be done, where, and why."""
    where = f"{exc.filename}" + (f" -> {exc.filename2}" if exc.filename2 else "")
    if exc.strerror and exc.filename:
        return f"{where}: {exc.strerror}"
    return one_line(exc) or type(exc).__name__


def write_traceback(command: str, exc: BaseException) -> str:
    """Write ``exc``'s traceback to a new file in the temporary folder; its path (or why not)."""
    try:
        fd, path = tempfile.mkstemp(
            prefix=f"coopgen-{command}-{time.strftime('%Y%m%d-%H%M%S')}-", suffix=".txt"
        )
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(f"coopgen {__version__} {command}: {' '.join(sys.argv)}\n")
            fh.write("".join(traceback.format_exception(exc)))
    except OSError as err:
        return f"(no traceback file: {os_problem(err)})"
    return path


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    name = f"coopgen {args.command}"
    try:
        return args.run(args)
    except ValueError as exc:  # every refusal of bad input is a ValueError naming what was wrong
        print(f"{name}: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # the reader went away (`coopgen info X | head`): nothing to report
        sys.stderr.close()
        return 0
    except OSError as exc:  # a file or folder the user named cannot be read or written
        print(f"{name}: {os_problem(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - a fault of coopgen: one line and a traceback file
        notes = "".join(f"; {one_line(note)}" for note in getattr(exc, "__notes__", ()))
        where = write_traceback(args.command, exc)
        print(f"{name}: internal error: {type(exc).__name__}: {one_line(exc)}{notes}; traceback in {where}",
              file=sys.stderr)  # fmt: skip
        return EXIT_INTERNAL
