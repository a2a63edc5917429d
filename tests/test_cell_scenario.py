"""A cell's scenario files (kind = "cell"): the default is the shipped two-arm case, `coopgen
simulate` runs it and writes its report, what it saves runs again to the same log, every field is
checked in one line (and a refused run writes nothing), the joint-space flags are refused, and
`coopgen derive` of a cell writes its default scenario beside it."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cells import CELLS, cell_folder

import coopgen
from coopgen.cli import main
from coopgen.objectspace import scenario as shipped
from coopgen.scenario import Scenario, ScenarioError, default_scenario
from coopgen.scenario.cell import cell_scenario, run_cell_scenario

SHORT = ["--duration", "0.05", "--backend", "casadi"]


@pytest.fixture(scope="module")
def ur5():
    return coopgen.load_model(cell_folder("two-ur5"))


def test_the_default_is_the_shipped_case_written_out(ur5) -> None:
    sc = default_scenario(ur5)
    assert sc.data["kind"] == "cell" and sc.data["plant"]["kind"] == "own"
    p = shipped.parameters(ur5)
    lam, kd = shipped.gains(ur5)
    assert np.array_equal(sc.data["adaptive"]["pi_hat0"], p.pi0) and np.array_equal(
        sc.data["robust"]["rho"], p.rho
    )
    assert np.array_equal(sc.data["computed_torque"]["lam"], lam) and np.array_equal(
        sc.data["adaptive"]["kd"], kd
    )
    assert sc.data["internal"] == list(shipped.INTERNAL)


def test_simulate_runs_it_writes_the_report_and_the_saved_scenario_runs_alike(ur5, tmp_path, capsys) -> None:
    out = tmp_path / "run"
    assert (
        main(["simulate", "--system", str(ur5.folder), *SHORT, "--controller", "robust", "--out", str(out)])
        == 0
    )
    first = json.loads(capsys.readouterr().out)
    (label,) = first
    assert "robust" in label and "own plant" in label
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "robust" and summary["plant"] == "own"
    log = np.load(out / "log.npz")
    assert log["x"].shape == (51, ur5.nx) and log["tau_arms"].shape == (51, ur5.m)
    assert "signal_u" in log and "| robust | own |" in (out / "results.md").read_text()
    assert main(["simulate", str(out / "scenario.toml"), "--backend", "casadi"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert list(again.values()) == list(first.values())


def test_the_log_is_the_library_run(ur5) -> None:
    sc = cell_scenario(ur5).with_values({"duration": 0.05, "controller": "computed_torque"})
    run = run_cell_scenario(sc, ur5, engine="casadi")
    ctrl = shipped.controllers(ur5)["computed_torque"]
    from coopgen.objectspace.simulate import simulate_cell

    direct = simulate_cell(
        ur5, shipped.demo_path(ur5), ctrl, shipped.parameters(ur5).true, 0.05, internal=shipped.INTERNAL
    )
    assert np.array_equal(run.log.x, direct.x) and np.array_equal(run.log.tau_arms, direct.tau_arms)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"path.turn": 3.0},
            "field 'path.turn' = 3.0: unknown field; expected one of kind, lift, turn_deg, times",
        ),
        ({"path.times": [1.0, 2.0]}, "field 'path.times' = [1.0, 2.0]: expected 3 durations (s) of at least"),
        ({"path.times": [1e-300, 1.0, 1.0]}, "field 'path.times' = [1e-300, 1.0, 1.0]: expected 3 durations"),
        (
            {"path.lift": 1e6},
            "path: the object's pose at t = 0.010 s, [0.5, 0.0, 1.4406] m, is out of the cell's reach",
        ),
        ({"internal": [1.0, 2.0]}, "field 'internal' = [1.0, 2.0]: expected 6 numbers"),
        ({"plant.kind": "gazebo"}, "field 'plant.kind' = 'gazebo': expected one of 'own', 'mujoco'"),
        ({"adaptive.kpi": -1.0}, "field 'adaptive.kpi' = -1.0: expected shape (130,), got ()"),
        ({"adaptive.kpi": [-1.0] * 130}, "field 'adaptive.kpi' = [-1.0, -1.0"),
        ({"adaptive.kd": [200.0] * 3 + [20.0, 10.0, 20.0]}, "field 'adaptive.lam, adaptive.kd'"),
        ({"plant.parameters": "table2"}, "field 'plant.parameters' = 'table2': no parameter set 'table2'"),
        (
            {"disturbances.friction_percent": 3.0},
            "field 'disturbances' = {'friction_percent': 3.0}: unknown field",
        ),
        ({"kind": "box"}, "field 'kind' = 'box': expected one of 'arm', 'cell'"),
        ({"dt": 1e-12}, "is 50000000000 steps, more than 1000000 in one run"),
        (
            {"kind": None},
            "field 'internal' = [20.0, 0.0, 0.0, 0.0, 0.0, 0.0]: unknown field",
        ),  # read as an arm's
    ],
)
def test_every_field_is_checked_in_one_line(ur5, tmp_path, capsys, change, message) -> None:
    path = tmp_path / "cell.toml"
    try:
        cell_scenario(ur5, system=str(ur5.folder)).with_values(change).save(path)
    except ScenarioError as exc:  # refused when the scenario is made
        assert message in str(exc) and len(str(exc).splitlines()) == 1
        return
    assert main(["simulate", str(path), *SHORT, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "run").exists()


def test_a_cell_scenario_naming_an_arm_is_refused(tmp_path, capsys, ur5) -> None:
    path = tmp_path / "cell.toml"
    cell_scenario(ur5, system="paper-arm").save(path)
    assert main(["simulate", str(path), *SHORT]) == 2
    err = capsys.readouterr().err.strip()
    assert "field 'system' = 'paper-arm'" in err and "'paper-arm' is not a cell" in err


@pytest.mark.parametrize("flag", [["--friction", "3"], ["--path", "line"], ["--saturate"], ["--T", "2"]])
def test_the_joint_space_flags_are_refused(ur5, capsys, flag) -> None:
    assert main(["simulate", "--system", str(ur5.folder), *SHORT, *flag]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{flag[0]}" in err and "cell" in err, err


def test_derive_writes_the_cells_default_scenario(tmp_path, capsys) -> None:
    out = tmp_path / "systems"
    assert main(["derive", str(CELLS / "two-ur5.toml"), "--out", str(out)]) == 0
    capsys.readouterr()
    sc = Scenario.load(out / "two-ur5" / "scenario.toml")
    assert sc.data["kind"] == "cell" and sc.data["system"] == "."
    assert sc.system_reference() == str((out / "two-ur5").resolve())


def test_a_shipped_cell_not_yet_derived_is_named_with_the_commands_that_run_it(capsys, monkeypatch) -> None:
    monkeypatch.delenv("COOPGEN_PATH", raising=False)
    assert main(["simulate", "--system", "two-panda"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "system 'two-panda': not found" in err
    assert "it is a shipped cell: derive it first, `coopgen derive " in err
    assert "cells/two-panda.toml --out cells`" in err
