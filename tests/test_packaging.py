"""A non-editable install works anywhere: the wheel, installed into a fresh virtual environment and
run from an unrelated folder, loads the shipped systems on both backends, runs the command line
(`info`, `reproduce --no-plots`), and with the `derive` extra derives a description into a folder
that loads back by path and through $COOPGEN_PATH. It installs no generically named package."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from conftest import ROOT

TOP_LEVEL = {"coopgen", "coopgen_derive"}


def _run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None, timeout: int = 900) -> str:
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, (
        f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    )
    return done.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("wheel")
    dist = base / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(dist), str(ROOT)], cwd=base)
    (wheel,) = dist.glob("coopgen-*.whl")
    venv = base / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], cwd=base)
    python = venv / "bin" / "python"
    _run([str(python), "-m", "pip", "install", "--quiet", f"{wheel}[derive]"], cwd=base)
    elsewhere = base / "elsewhere"
    elsewhere.mkdir()
    return {"wheel": wheel, "python": python, "bin": venv / "bin", "cwd": elsewhere, "base": base}


def _env(installed: dict[str, Path], **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "COOPGEN", "VIRTUAL_ENV"))}
    env["PATH"] = f"{installed['bin']}{os.pathsep}{env.get('PATH', '')}"
    env["COOPGEN_CACHE"] = str(installed["base"] / "cache")
    env.update(extra)
    return env


def test_the_wheel_carries_systems_descriptions_and_templates_and_no_generic_package(installed) -> None:
    names = zipfile.ZipFile(installed["wheel"]).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top == TOP_LEVEL, top
    for needed in (
        "coopgen/systems/index.json",
        "coopgen/systems/paper/model.json",
        "coopgen/systems/paper/Y.casadi",
        "coopgen/systems/paper/c/paper.c",
        "coopgen_derive/models/paper-arm.toml",
        "coopgen_derive/emit/c/templates/system.c.jinja",
        "coopgen_derive/emit/c/templates/controllers/adaptive.c.jinja",
        "coopgen_derive/emit/c/templates/simulate.c.jinja",
        "coopgen/backends/extension.c",
        "coopgen/backends/extension.h",
    ):
        assert needed in names, needed
    size = installed["wheel"].stat().st_size
    print(f"\nwheel: {installed['wheel'].name}, {size / 1e6:.2f} MB, {len(names)} files")


def test_installed_runtime_loads_both_backends_from_elsewhere(installed) -> None:
    script = textwrap.dedent(
        """
        import json, sys
        import numpy as np
        import coopgen
        q = [0.1, 0.7, -1.1]
        a = coopgen.load_model("paper")
        c = coopgen.load_model("paper", backend="c")
        assert "site-packages" in str(a.folder), a.folder
        assert c.backend.extension is not None, c.backend.fast_error  # built from the installed glue
        print(json.dumps({
            "diff": float(np.abs(a.H(q) - c.H(q)).max()),
            "H00": float(a.H(q)[0, 0]),
            "sympy": "sympy" in sys.modules,
            "systems": coopgen.available_models(),
        }))
        """
    )
    out = json.loads(_run([str(installed["python"]), "-c", script], installed["cwd"], _env(installed)))
    assert out["diff"] <= 1e-14 * abs(out["H00"]) and out["H00"] > 0
    assert not out["sympy"]
    assert {"paper", "paper-arm", "facing"} <= set(out["systems"])


def test_installed_command_line_runs_from_elsewhere(installed) -> None:
    env = _env(installed)
    coopgen = str(installed["bin"] / "coopgen")
    assert _run([coopgen, "--version"], installed["cwd"], env).startswith("coopgen ")
    assert "base (identifiable) parameters" in _run([coopgen, "info", "paper"], installed["cwd"], env)
    results = installed["cwd"] / "results"
    _run([coopgen, "reproduce", "--no-plots", "--out", str(results)], installed["cwd"], env)
    data = json.loads((results / "results.json").read_text())
    assert set(data["line"]) == {"adaptive", "robust", "computed_torque"}
    assert "figures_skipped" in data or "figures" not in data


def test_installed_derive_extra_derives_a_description_that_loads_back(installed) -> None:
    env = _env(installed)
    models = _run(
        [
            str(installed["python"]),
            "-c",
            "import coopgen_derive, pathlib; print(pathlib.Path(coopgen_derive.__file__).parent / 'models')",
        ],
        installed["cwd"],
        env,
    ).strip()
    out = installed["cwd"] / "mine"
    _run(
        [str(installed["bin"] / "coopgen"), "derive", f"{models}/planar-2link.toml", "--out", str(out)],
        installed["cwd"],
        env,
    )
    script = (
        "import coopgen, sys; m = coopgen.load_model(sys.argv[1]); n = coopgen.load_model('planar-2link');"
        "print(m.folder, n.folder, float(m.H([0.2, 0.3])[0, 0]))"
    )
    by_path, by_name, h00 = _run(
        [str(installed["python"]), "-c", script, str(out / "planar-2link")],
        installed["cwd"],
        _env(installed, COOPGEN_PATH=str(out)),
    ).split()
    assert Path(by_path) == out / "planar-2link" and Path(by_name) == out / "planar-2link"
    assert float(h00) > 0
    # derive wrote the system's default scenario beside it, and it runs from anywhere
    scenario = out / "planar-2link" / "scenario.toml"
    assert "a start for tuning, not tuned" in scenario.read_text()
    printed = _run(
        [str(installed["bin"] / "coopgen"), "simulate", str(scenario), "--set", "duration=0.2"],
        installed["cwd"],
        env,
    )
    assert "planar-2link joint adaptive" in printed
