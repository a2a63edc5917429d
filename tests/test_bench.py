"""``make bench`` in its quick mode, so that the benchmarks cannot rot: every part runs, checks
that its engines do the same work (the scripts exit non-zero when they do not), and reports its
figures. Nothing here asserts a speed."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import pytest
from conftest import ROOT


def test_make_bench_runs_in_quick_mode(tmp_path):
    make = shutil.which("make")
    if make is None:
        pytest.skip("no make")
    figures = tmp_path / "fast.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    run = subprocess.run(
        [make, "-s", "bench-run", f"PY={sys.executable}", "BENCH_FLAGS=--quick"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "| C, ctypes |" in run.stdout and "goals (reported, not asserted):" in run.stdout
    assert "Y / floor = " in run.stdout  # bench_recursive.py: the kernels ran and matched Pinocchio
    again = subprocess.run(
        [sys.executable, "bench/bench_fastpath.py", "--quick", "--json", str(figures)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr[-3000:]
    data = json.loads(figures.read_text())
    assert data["quick"] is True
    values = [
        data["whole_run"]["ratio"], data["whole_run"]["ratio_casadi_y"], data["calls"]["Y"]["ratio"],
        data["stacked"]["paper-arm c"]["ratio"], data["sweep"]["runs_per_second_per_core"],
        data["reproduce"]["seconds"],
    ]  # fmt: skip
    assert all(math.isfinite(v) and v > 0 for v in values), values
    assert data["sweep"]["runs"] == 8 and data["whole_run"]["max_error_mujoco_rad"] < 0.05


@pytest.mark.slow
def test_the_cell_bench_runs_in_quick_mode(tmp_path):
    """bench_cell.py --quick: the cell's whole-run C, its CasADi engine and the MuJoCo loop run,
    and the C and CasADi runs are the same run (the script exits non-zero otherwise)."""
    figures = tmp_path / "cell.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    run = subprocess.run(
        [sys.executable, "bench/bench_cell.py", "--quick", "--json", str(figures)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    data = json.loads(figures.read_text())
    assert data["quick"] is True and data["steps"] == 200 and data["c_casadi_difference"] <= 1e-9
    assert all(math.isfinite(data[k]) and data[k] > 0 for k in ("c_s", "casadi_s", "mujoco_s"))
