"""Command lines that cannot run and the one line each ends with: the cases of tests/test_cli_errors.py
and the table "Command line" of docs/errors.md.

A case is an argv (``TMP`` stands for a fresh folder holding ``a-file``, a regular file, and
``read-only/``, a folder nobody may write to; ``CELL`` for the two-UR5 cell's folder, derived on
first use) and a fragment of the one line it must print on
stderr. ``unprivileged`` cases run with the effective uid of ``nobody`` when the tests run as root
(root writes anywhere). ``inject`` makes the run fail inside the engine, as an internal error
would. ``python tests/errors_doc.py`` rewrites the docs from the cases.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

from description_error_cases import MODELS

from coopgen.cli import EXIT_INTERNAL, EXIT_USAGE, main

NOBODY = 65534
TRACEBACK = re.compile(r"/\S*coopgen-\w+-[\w-]+\.txt")


@dataclass(frozen=True)
class Case:
    id: str
    argv: tuple[str, ...]
    fragment: str
    code: int = EXIT_USAGE
    unprivileged: bool = False
    inject: bool = False


def sim(id: str, args: str, fragment: str, **kw: object) -> Case:
    return Case(id, ("simulate", *args.split()), fragment, **kw)  # type: ignore[arg-type]


CASES: list[Case] = [
    sim(
        "control-rate-zero",
        "--control-rate 0",
        "argument --control-rate: expected a positive finite number, got '0'",
    ),
    sim(
        "duration-inf", "--duration inf", "argument --duration: expected a positive finite number, got 'inf'"
    ),
    sim("payload-nan", "--payload nan", "argument --payload: expected a finite number >= 0, got 'nan'"),
    sim("dt-negative", "--dt -1", "argument --dt: expected a positive finite number, got '-1'"),
    sim("dt-word", "--dt fast", "argument --dt: expected a number, got 'fast'"),
    sim("T-zero", "--T 0", "argument --T: expected a positive finite number"),
    sim("friction-over-100", "--friction 150", "argument --friction: expected a percentage from 0 to 100"),
    sim("error-bound-negative", "--error-bound -0.5", "argument --error-bound: expected a positive number"),
    sim("lam-nan", "--lam 50,nan,50", "argument --lam: expected comma-separated finite numbers"),
    sim("waypoints-2d", "--waypoints 0.4,0;0.5,0.1", "argument --waypoints: expected 'x,y,z; x,y,z; ...'"),
    sim("unknown-controller", "--controller pid", "argument --controller: invalid choice: 'pid'"),
    sim("unknown-option", "--speed 2", "unrecognized arguments: --speed"),
    sim("unknown-system", "--system paper-arms", "system 'paper-arms': not found"),
    sim(
        "unknown-plant",
        "--system paper-arm --plant table9",
        "field 'plant.parameters' = 'table9': no parameter set 'table9'",
    ),
    sim(
        "plant-too-short",
        "--system paper-arm --plant 1,2,3",
        "'plant.parameters' = [1.0, 2.0, 3.0]: expected shape (8,), got (3,)",
    ),
    sim("torque-three-numbers", "--system paper-arm --torque-disturbance 1,2,3", "expected AMP or AMP,HZ"),
    sim(
        "lam-wrong-length",
        "--system paper-arm --lam 1,2",
        "field 'adaptive.lam' = [1.0, 2.0]: expected shape (3,), got (2,)",
    ),
    sim("semicircle-two-joints", "--system planar-2link --path semicircle", "has 2 joints, no 3-D tool path"),
    sim(
        "waypoints-out-of-reach",
        "--system paper-arm --dt 1e-3 --waypoints 0.4,-0.3,0.3;1.5,0,0.5",
        "leaves the workspace at t = ",
    ),
    sim(
        "waypoints-leave-closed-chain",
        "--system facing --dt 1e-3 --waypoints 0.5,0,0.6;0.5,0.4,0.6",
        "leaves the closed chain's workspace at t = ",
    ),
    sim("out-is-a-file", "--out TMP/a-file", "argument --out: TMP/a-file exists and is not a folder"),
    sim("out-under-a-file", "--out TMP/a-file/run", "argument --out: TMP/a-file/run: TMP/a-file is a file"),
    sim(
        "out-not-writable",
        "--out TMP/read-only",
        "argument --out: TMP/read-only: cannot write in it (Permission denied)",
        unprivileged=True,
    ),
    sim(
        "out-in-read-only-folder",
        "--out TMP/read-only/run",
        "argument --out: TMP/read-only/run: cannot create it in TMP/read-only (Permission denied)",
        unprivileged=True,
    ),
    sim(
        "internal-error",
        "--system paper-arm --duration 0.5 --engine casadi --out TMP/run",
        "internal error: SimulationFailed: paper-arm/adaptive: simulation failed at t = 0.2000 s: "
        "RuntimeError: injected fault; the log up to t = 0.1999 s is in TMP/run; traceback in TRACEBACK",
        code=EXIT_INTERNAL,
        inject=True,
    ),
    Case(
        "reproduce-out-is-a-file",
        ("reproduce", "--out", "TMP/a-file"),
        "TMP/a-file exists and is not a folder",
    ),
    Case("reproduce-dt-zero", ("reproduce", "--dt", "0"), "argument --dt: expected a positive finite number"),
    Case(
        "derive-missing-file",
        ("derive", "TMP/missing.toml", "--out", "TMP/out"),
        "TMP/missing.toml: no such description file",
    ),
    Case(
        "derive-out-is-a-file",
        ("derive", str(MODELS / "planar-2link.toml"), "--out", "TMP/a-file"),
        "argument --out: TMP/a-file exists and is not a folder",
    ),
    Case(
        "derive-bad-description",
        ("derive", "TMP/a-file", "--out", "TMP/out"),
        "TMP/a-file: not valid TOML",
    ),
    Case(
        "demo-unknown-cell",
        ("demo", "two-arms", "--out", "TMP/demo", "--system", "two-kukas"),
        "system 'two-kukas': no shipped cell description two-kukas.toml",
    ),
    Case(
        "demo-out-is-a-file",
        ("demo", "two-arms", "--out", "TMP/a-file"),
        "argument --out: TMP/a-file exists and is not a folder",
    ),
    Case(
        "demo-duration-zero",
        ("demo", "two-arms", "--out", "TMP/demo", "--duration", "0"),
        "argument --duration: expected a positive finite number, got '0'",
    ),
    Case(
        "cell-simulate-joint-space-flag",
        ("simulate", "--system", "CELL", "--friction", "3", "--backend", "casadi"),
        "--friction: not a field of a cell scenario ('CELL' runs in object space)",
    ),
    Case(
        "cell-simulate-joint-space-path",
        ("simulate", "--system", "CELL", "--path", "line", "--backend", "casadi"),
        "--path line: 'two-ur5' is a cell; its path is the object's pose path",
    ),
    Case(
        "cell-simulate-unknown-field",
        ("simulate", "--system", "CELL", "--set", "path.turn=3", "--backend", "casadi"),
        "field 'path.turn' = 3: unknown field; expected one of kind, lift, turn_deg, times",
    ),
    Case(
        "cell-simulate-python-engine",
        ("simulate", "--system", "CELL", "--engine", "python", "--backend", "casadi", "--duration", "0.01"),
        "engine: 'python' is not one of auto, c, casadi",
    ),
    Case("info-unknown-system", ("info", "no-such-system"), "system 'no-such-system': not found"),
    Case("info-no-system", ("info",), "the following arguments are required: system"),
    Case("unknown-command", ("frobnicate",), "argument command: invalid choice: 'frobnicate'"),
]


def make_folder(base: Path) -> None:
    """TMP: ``a-file`` and ``read-only/``, reachable by an unprivileged user."""
    base.chmod(0o755)
    (base / "a-file").write_text("x = = 1\n")
    (base / "read-only").mkdir(mode=0o555)
    (base / "read-only").chmod(0o555)


@contextlib.contextmanager
def unprivileged(active: bool) -> Iterator[None]:
    """The effective uid of ``nobody`` for the block, when running as root."""
    if not (active and os.geteuid() == 0):
        yield
        return
    os.seteuid(NOBODY)
    try:
        yield
    finally:
        os.seteuid(0)


def fail_at_first_progress(self: object, fraction: float) -> None:
    raise RuntimeError("injected fault")


def run_case(case: Case, base: Path) -> tuple[int, str]:
    """(exit status, stderr) of the case, with ``base`` written TMP and a traceback's path TRACEBACK.
    An unprivileged case runs in a folder of its own in the temporary folder, which ``nobody`` can
    reach (``base`` may sit in a folder only its owner can enter)."""
    if case.unprivileged and os.geteuid() == 0:
        own = Path(tempfile.mkdtemp(prefix="coopgen-cli-"))
        try:
            make_folder(own)
            return _run(case, own)
        finally:
            shutil.rmtree(own)
    return _run(case, base)


def _run(case: Case, base: Path) -> tuple[int, str]:
    cell = cell_reference() if "CELL" in case.argv else "CELL"
    argv = [a.replace("TMP", str(base)).replace("CELL", cell) for a in case.argv]
    err = io.StringIO()
    patch = (
        mock.patch("coopgen.sim.progress.ProgressBar.__call__", fail_at_first_progress)
        if case.inject
        else contextlib.nullcontext()
    )
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()), patch:
        with unprivileged(case.unprivileged):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's errors end the parse
                code = int(exc.code or 0)
    trace = traceback_file(err.getvalue())
    if trace is not None:  # the case checks the line; the file itself, test_cli_errors.py
        trace.unlink(missing_ok=True)
    text = err.getvalue().replace(str(base), "TMP").replace(cell, "CELL")
    return code, TRACEBACK.sub("TRACEBACK", text)


def cell_reference() -> str:
    from cells import cell_folder

    return str(cell_folder("two-ur5"))


def traceback_file(stderr_text: str) -> Path | None:
    """The traceback file named in a raw (not yet normalised) stderr text."""
    m = TRACEBACK.search(stderr_text)
    return Path(m.group(0)) if m else None
