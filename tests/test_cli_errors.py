"""Every command ends with one line: (a) each case of cli_error_cases.py prints exactly one line on
stderr with its exit status, never a traceback, and docs/errors.md's "Command line" table is the
cases; (b) --out is checked before any work; (c) an internal error keeps the run's log and writes
its traceback to the file the line names; (d) every shipped system's default task runs, and the
frame of its tool points is documented.
"""

from __future__ import annotations

import difflib
import json
from pathlib import Path

import numpy as np
import pytest
from cli_error_cases import CASES, make_folder, run_case, traceback_file
from errors_doc import COMMAND_LINE, DOCS, command_line_section, section_of

import coopgen
from coopgen.cli import main
from coopgen.scenario import default_scenario
from coopgen.sim import ERROR_BOUND

SYSTEMS = coopgen.available_models()


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    base = tmp_path / "cli"
    base.mkdir()
    make_folder(base)
    return base


def test_the_table_has_distinct_cases() -> None:
    assert len(CASES) >= 25
    assert len({c.id for c in CASES}) == len({c.argv for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_a_command_that_cannot_run_ends_with_one_line(case, folder: Path) -> None:
    code, text = run_case(case, folder)
    assert code == case.code, text
    assert text.endswith("\n") and text.count("\n") == 1, f"not one line:\n{text}"
    assert text.startswith("coopgen") and "Traceback" not in text, text
    assert case.fragment in text, text


def test_docs_errors_md_has_the_command_line_table(tmp_path: Path) -> None:
    current = section_of(DOCS.read_text(), COMMAND_LINE)
    expected = command_line_section(tmp_path)
    if current != expected:  # python tests/errors_doc.py rewrites it
        diff = "\n".join(difflib.unified_diff(current.splitlines(), expected.splitlines(), lineterm=""))
        pytest.fail(f"docs/errors.md differs from cli_error_cases.py; run python tests/errors_doc.py\n{diff}")


def test_out_is_checked_before_any_work(folder: Path, monkeypatch, capsys) -> None:
    loaded = []
    monkeypatch.setattr("coopgen.cli.simulate.load_model", lambda *a, **k: loaded.append(a))
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--system", "paper", "--out", str(folder / "a-file")])
    assert info.value.code == 2 and loaded == []
    assert "exists and is not a folder" in capsys.readouterr().err
    assert not (folder / "a-file").is_dir() and (folder / "a-file").read_text() == "x = = 1\n"


def test_an_internal_error_keeps_the_log_and_writes_the_traceback(folder: Path) -> None:
    (case,) = [c for c in CASES if c.inject]
    import io
    from contextlib import redirect_stderr
    from unittest import mock

    from cli_error_cases import fail_at_first_progress

    err = io.StringIO()
    argv = [a.replace("TMP", str(folder)) for a in case.argv]
    with (
        redirect_stderr(err),
        mock.patch("coopgen.sim.progress.ProgressBar.__call__", fail_at_first_progress),
    ):
        assert main(argv) == 1
    line = err.getvalue()
    trace = traceback_file(line)
    assert trace is not None and trace.is_file(), line
    text = trace.read_text()
    assert "Traceback (most recent call last)" in text and "RuntimeError: injected fault" in text
    assert "SimulationFailed" in text
    trace.unlink()
    out = folder / "run"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and "simulation failed at t = 0.2000 s" in summary["message"]
    log = np.load(out / "log.npz")
    assert len(log["t"]) == 2000 and log["t"][-1] == pytest.approx(summary["t_end"]) == pytest.approx(0.1999)
    assert np.all(np.isfinite(log["q"]))


# --- default tasks ------------------------------------------------------------------------------------
@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize("controller", ["adaptive", "robust", "computed_torque"])
def test_every_system_runs_its_default_task(system, controller, tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    code = main(
        ["simulate", "--system", system, "--controller", controller, "--dt", "1e-3", "--out", str(out)]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["t_end"] == pytest.approx(3.0)
    worst = np.radians(max(summary["metrics"]["max_abs_error_deg"]))
    assert worst < ERROR_BOUND
    log = np.load(out / "log.npz")
    moved = np.abs(log["q_des"][-1] - log["q_des"][0]).max()
    assert moved > 0.05  # the task is a motion, not a hold


def test_facing_runs_with_every_default(capsys) -> None:
    """The command that stopped at t = 0.017 s with |e_2| = 322 rad on the paper's path."""
    assert main(["simulate", "--system", "facing"]) == 0
    metrics = json.loads(capsys.readouterr().out)["facing line adaptive"]
    assert max(metrics["max_abs_error_deg"]) < 1.0


def test_default_tasks_lie_in_the_documented_frame() -> None:
    """Tool points are of the first arm's tool in that arm's base frame: for the paper's systems
    the paper's positions 1 and 2, for facing a line that starts at the nominal grasp."""
    path = default_scenario(coopgen.load_model("paper")).table("path")
    assert path["p1"] == [0.40, -0.30, 0.30] and path["p2"] == [0.40, 0.30, 0.60]
    facing = coopgen.load_model("facing")
    path = default_scenario(facing).table("path")
    assert path["relative"] and path["p1"] == [0.0, 0.0, 0.0]  # from the tool point at q_start
    assert np.allclose(path["q_start"], facing.q_nominal, atol=1e-3)
    planar = default_scenario(coopgen.load_model("planar-2link")).table("path")
    assert planar["kind"] == "joint" and all(len(p) == 2 for p in planar["points"])
    assert "first arm in that arm's base frame" in " ".join(_help("simulate").split())


def _help(command: str) -> str:
    import io
    from contextlib import redirect_stdout

    out = io.StringIO()
    with redirect_stdout(out), pytest.raises(SystemExit):
        main([command, "--help"])
    return out.getvalue()


@pytest.mark.parametrize(
    "raised, code, line",
    [
        (
            PermissionError(13, "Permission denied", "/data/run/log.npz"),
            2,
            "/data/run/log.npz: Permission denied",
        ),
        (OSError(28, "No space left on device", "/data/run"), 2, "/data/run: No space left on device"),
        (KeyboardInterrupt(), 130, "interrupted"),
        (ZeroDivisionError("float division by zero"), 1, "internal error: ZeroDivisionError: float division"),
    ],
)
def test_the_top_level_handler_turns_each_kind_of_failure_into_one_line(
    raised, code, line, monkeypatch, capsys
):
    def fail(args):
        raise raised

    monkeypatch.setattr("coopgen.cli.info.load_model", lambda *a: fail(a))
    assert main(["info", "paper-arm"]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"coopgen info: {line}"), err
    trace = traceback_file(err)
    assert (trace is not None) == (code == 1)
    if trace is not None:
        assert "ZeroDivisionError: float division by zero" in trace.read_text()
        trace.unlink()
