"""Sweeps: the rows of a sweep are the runs' own figures (checked against simulate), the same for
the same seed on the local processes and on a two-worker dask.distributed.LocalCluster; a run that
diverges or is refused is a row with its reason; the parameters are drawn inside the box (or the
given ranges) and gains on a grid; bad files and flags are one-line errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from coopgen import load_model
from coopgen.cli import main
from coopgen.errors import InputError
from coopgen.paper.reproduce import run_figures
from coopgen.paper.scenario import paper_controller, paper_path
from coopgen.sim import simulate
from coopgen.sweep import SweepSpec, draw_samples, run_sweep
from coopgen.sweep.records import read_parquet
from coopgen.tasks.paths import QuinticTimeLaw

SPEC = SweepSpec(system="paper", backend="c", controllers=("adaptive", "robust"), duration=0.5)


def same_rows(a: list[dict], b: list[dict]) -> bool:
    """Equal rows, NaN equal to NaN."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if x.keys() != y.keys():
            return False
        for k in x:
            u, v = x[k], y[k]
            if not (
                u == v or (isinstance(u, float) and isinstance(v, float) and math.isnan(u) and math.isnan(v))
            ):
                return False
    return True


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    summary = run_sweep(SPEC, out, 8, 3, "table2", workers=2, progress=False)
    return out, summary


def test_rows_are_the_runs_figures(local):
    out, summary = local
    rows, settings = read_parquet(out / "runs.parquet")
    assert summary["runs"] == len(rows) == 16 and summary["counts"]["complete"] == 16
    assert settings["seed"] == 3 and settings["spec"]["controllers"] == ["adaptive", "robust"]
    assert [(r["run"], r["controller"]) for r in rows] == [
        (i, c) for i in range(8) for c in ("adaptive", "robust")
    ]
    model = load_model("paper", backend="c")
    for row in (rows[0], rows[13]):  # two runs recomputed here, outside the sweep
        plant = [row[f"plant_{name}"] for name in model.param_names]
        ctrl = paper_controller(model, row["controller"], "line")
        log = simulate(model, paper_path("line"), ctrl, plant=plant, duration=0.5, law=QuinticTimeLaw(2.0))
        figures = run_figures(log)
        for key, values in figures.items():
            got = [row[f"{key}_{j + 1}"] for j in range(3)] if isinstance(values, list) else row[key]
            assert got == values, key
        assert [row[f"kd_{j + 1}"] for j in range(3)] == list(ctrl.bind(model).kd)
    assert (out / "summary.png").stat().st_size > 10_000
    assert json.loads((out / "sweep.json").read_text())["runs_per_second_per_core"] > 0


def test_parameters_are_drawn_inside_the_box_and_by_the_seed(local):
    rows, _ = read_parquet(local[0] / "runs.parquet")
    model = load_model("paper")
    lo = np.minimum(model.param_sets["table2"], model.param_sets["table3"])
    hi = np.maximum(model.param_sets["table2"], model.param_sets["table3"])
    plants = np.array([[r[f"plant_{n}"] for n in model.param_names] for r in rows[::2]])
    assert np.all(plants >= lo) and np.all(plants <= hi)
    varied = hi > lo
    assert np.all(plants[:, varied].std(axis=0) > 0)  # every parameter with a range is drawn
    again = draw_samples(model, 8, 3, model.param_sets["table2"])
    assert np.array_equal(np.array([s.plant for s in again]), plants)
    other = draw_samples(model, 8, 4, model.param_sets["table2"])
    assert not np.array_equal(np.array([s.plant for s in other]), plants)


def test_dask_cluster_gives_the_same_rows(local, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        summary = run_sweep(
            SPEC, tmp_path, 8, 3, "table2", executor_name="dask", scheduler=cluster.scheduler_address,
            progress=False, plot=False,
        )  # fmt: skip
    assert summary["executor"] == "dask"
    assert same_rows(read_parquet(tmp_path / "runs.parquet")[0], read_parquet(local[0] / "runs.parquet")[0])


def test_a_run_that_diverges_or_is_refused_is_a_row_with_its_reason(tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text("[gains]\nkd = [[15, 30, 10], [-15, -30, -10]]\nkpi = [0.5, 0.0]\n")
    spec = SweepSpec(system="paper", backend="c", controllers=("adaptive",), duration=1.0)
    summary = run_sweep(spec, tmp_path / "out", 2, 0, "table2", grid=grid, workers=2, progress=False)
    rows, _ = read_parquet(tmp_path / "out" / "runs.parquet")
    assert len(rows) == 8 and summary["counts"] == {"complete": 2, "diverged": 2, "failed": 4}
    by = {(r["grid"], r["status"]) for r in rows}
    assert by == {(0, "complete"), (2, "diverged"), (1, "failed"), (3, "failed")}
    for r in rows:
        if r["status"] == "diverged":
            assert "exceeds the error bound" in r["reason"] and 0 < r["t_end"] < 1.0
            assert math.isnan(r["rms_error_deg_1"])
        elif r["status"] == "failed":
            assert "kpi" in r["reason"] and "positive" in r["reason"]
        else:
            assert r["reason"] == "" and r["rms_error_deg_2"] > 0 and r["kpi_1"] == 0.5


def test_ranges_file_and_its_errors(tmp_path):
    model = load_model("paper")
    ranges = tmp_path / "r.toml"
    ranges.write_text("[parameters]\npi12 = [0.4, 1.2]\n")
    samples = draw_samples(model, 50, 1, model.param_sets["table2"], ranges=ranges)
    plants = np.array([s.plant for s in samples])
    assert np.all(plants[:, :-1] == model.param_sets["table2"][:-1])  # the others stay
    assert plants[:, -1].min() >= 0.4 and plants[:, -1].max() <= 1.2 and plants[:, -1].std() > 0.1
    for text, message in [
        ("[parameters]\npi99 = [0, 1]\n", "field 'parameters.pi99': 'paper' has no parameter 'pi99'"),
        ("[parameters]\npi1 = [2, 1]\n", "field 'parameters.pi1' = [2, 1]: low > high"),
        ("[parameters]\npi1 = [0, 'x']\n", "field 'parameters.pi1' = 'x': expected a finite number"),
        ("[params]\npi1 = [0, 1]\n", "field 'params': expected only [parameters]"),
        ("pi1 = [", "not valid TOML"),
    ]:
        ranges.write_text(text)
        with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")):
            draw_samples(model, 2, 0, model.param_sets["table2"], ranges=ranges)


def test_command_line_sweep_and_its_refusals(tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["sweep", "--samples", "3", "--seed", "2", "--duration", "0.2", "--controller", "robust",
                 "--out", str(out), "--workers", "1", "--quiet", "--no-plots"])  # fmt: skip
    assert code == 0 and "3 runs (3 complete" in capsys.readouterr().out
    rows, settings = read_parquet(out / "runs.parquet")
    assert [r["controller"] for r in rows] == ["robust"] * 3 and settings["spec"]["duration"] == 0.2
    for argv, message in [
        (["--executor", "dask"], "give the cluster's --scheduler"),
        (["--controllers", "adaptive,pid"], "--controllers: expected some of"),
        (["--samples", "0"], "--samples: expected a whole number of runs >= 1"),
        (["--plant", "tableX"], "--plant 'tableX': neither a parameter set"),
    ]:
        code = main(["sweep", "--out", str(tmp_path / "bad"), "--quiet", *argv])
        assert code == 2 and message in capsys.readouterr().err, argv
