"""Generation is crash-safe: a failure at any step of ``generate`` (collected by a recording fault
hook) leaves every system folder whole, as it was or as it is now, and the next run finishes the
job with nothing left behind. Checked for both ways of installing a folder (Linux's atomic exchange
and the two renames used elsewhere), for an exception (in this process) and for a crash (a child
process that dies at the step, so that the next run must recover what it left), on a pair of
systems (planar-2link, paper-arm) in a --out holding an earlier generation of both, with one
description changed so that it derives again.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import MODELS, ROOT, generation_env
from coopgen_derive import output
from coopgen_derive.describe.arm import load_arm
from coopgen_derive.describe.toml_export import description_to_toml
from coopgen_derive.generate import generate

import coopgen

SYSTEMS = ("planar-2link", "paper-arm")
CHANGED = "planar-2link"
EDIT = ("m2 = 1.5", "m2 = 1.6")


class Fault(RuntimeError):
    pass


def _quiet(*_: object) -> None:
    pass


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Descriptions (old and changed), an earlier generation of both, and the expected files of a
    system folder (every name a complete generation writes)."""
    base = tmp_path_factory.mktemp("faults")
    old, new = base / "old", base / "new"
    for folder in (old, new):
        folder.mkdir()
        for name in SYSTEMS:
            shutil.copy(MODELS / f"{name}.toml", folder / f"{name}.toml")
    text = (new / f"{CHANGED}.toml").read_text()
    assert text.count(EDIT[0]) == 1
    (new / f"{CHANGED}.toml").write_text(text.replace(*EDIT))
    earlier = base / "earlier"
    generate(earlier, [old / f"{n}.toml" for n in SYSTEMS], log=_quiet)
    return {"old": old, "new": new, "earlier": earlier}


def _models(world: dict[str, Path]) -> list[Path]:
    return [world["new"] / f"{n}.toml" for n in SYSTEMS]


def _files(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _normalised(path: Path) -> str:
    return description_to_toml(load_arm(path), annotate=False)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _leftovers(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if output.LEFTOVER.match(p.name) or p.name.startswith("."))


def _check_whole(out: Path, world: dict[str, Path], complete: dict[str, set[str]]) -> None:
    """Every system folder is a whole generation of the old or of the new description."""
    for name in SYSTEMS:
        folder = out / name
        assert folder.is_dir(), f"{name} is missing from {sorted(p.name for p in out.iterdir())}"
        files = set(_files(folder))
        assert files == complete[name], f"{name}: files {sorted(files ^ complete[name])}"
        # the folder keeps the normalised description it was generated from, old or new
        recorded = json.loads((folder / "model.json").read_text())["source_sha256"]
        assert recorded == _sha(folder / "description.toml")
        normalised = {_normalised(world[k] / f"{name}.toml") for k in ("old", "new")}
        assert (folder / "description.toml").read_text() in normalised
        model = coopgen.load_model(folder)  # every saved Function loads
        assert model.name == name and model.H(model.q_nominal).shape == (model.n, model.n)
    index = json.loads((out / "index.json").read_text())
    assert set(index) == set(SYSTEMS)


def _steps(world: dict[str, Path], tmp: Path, exchange: bool, monkeypatch) -> tuple[list[str], Path]:
    """The step names of a run on a copy of the earlier generation, and that run's result."""
    if not exchange:
        monkeypatch.setattr(output, "_exchange", lambda a, b: False)
    out = tmp / "recorded"
    shutil.copytree(world["earlier"], out)
    steps: list[str] = []
    generate(out, _models(world), log=_quiet, fault=steps.append)
    return steps, out


@pytest.mark.parametrize("exchange", [True, False], ids=["exchange", "two-renames"])
def test_an_exception_at_any_step_leaves_every_folder_whole(
    world, tmp_path: Path, monkeypatch, exchange
) -> None:
    steps, recorded = _steps(world, tmp_path, exchange, monkeypatch)
    install = f"exchanged {CHANGED}" if exchange else f"moved {CHANGED} aside"
    assert steps == [f"staged {CHANGED}", install, "write index.json"], steps
    complete = {name: set(_files(recorded / name)) for name in SYSTEMS}
    for k, step in enumerate(steps):
        out = tmp_path / f"run-{k}"
        shutil.copytree(world["earlier"], out)

        def fail(name: str, at: str = step) -> None:
            if name == at:
                raise Fault(at)

        with pytest.raises(Fault):
            generate(out, _models(world), log=_quiet, fault=fail)
        _check_whole(out, world, complete)
        assert _leftovers(out) == [], step
        generate(out, _models(world), log=_quiet)
        assert _leftovers(out) == [] and _files(out / CHANGED) == _files(recorded / CHANGED), step
        assert _files(out / "paper-arm") == _files(world["earlier"] / "paper-arm")


CRASH = """
import os, sys
from pathlib import Path
from coopgen_derive import output
from coopgen_derive.generate import generate
out, step, exchange = Path(sys.argv[1]), sys.argv[2], sys.argv[3] == "1"
if not exchange:
    output._exchange = lambda a, b: False
def die(name):
    if name == step:
        os._exit(17)  # no finally blocks, no clean-up: as a kill would leave it
generate(out, [Path(p) for p in sys.argv[4:]], log=lambda *a: None, fault=die)
"""


@pytest.mark.parametrize("exchange", [True, False], ids=["exchange", "two-renames"])
def test_a_crash_at_any_step_is_recovered_by_the_next_run(
    world, tmp_path: Path, monkeypatch, exchange
) -> None:
    steps, recorded = _steps(world, tmp_path, exchange, monkeypatch)
    complete = {name: set(_files(recorded / name)) for name in SYSTEMS}
    for k, step in enumerate(steps):
        out = tmp_path / f"crash-{k}"
        shutil.copytree(world["earlier"], out)
        args = [str(out), step, "1" if exchange else "0", *map(str, _models(world))]
        run = subprocess.run(
            [sys.executable, "-c", CRASH, *args],
            cwd=ROOT,
            env=generation_env(),
            capture_output=True,
            text=True,
        )
        assert run.returncode == 17, run.stderr
        aside = [p for p in out.iterdir() if output.LEFTOVER.match(p.name) and ".old-" in p.name]
        if aside:  # between the two renames: the old folder is aside, restored by the next run
            assert not exchange and step == f"moved {CHANGED} aside" and not (out / CHANGED).exists()
        else:
            _check_whole(out, world, complete)
        generate(out, _models(world), log=_quiet)
        assert _leftovers(out) == [], step
        _check_whole(out, world, complete)
        assert (out / CHANGED / "description.toml").read_text() == _normalised(
            world["new"] / f"{CHANGED}.toml"
        )
        assert _files(out / "paper-arm") == _files(world["earlier"] / "paper-arm")


def test_generating_one_description_leaves_the_other_systems_byte_identical(world, tmp_path: Path) -> None:
    out = tmp_path / "out"
    shutil.copytree(world["earlier"], out)
    before = _files(out / "paper-arm")
    stamps = {p: p.stat().st_mtime_ns for p in (out / "paper-arm").rglob("*")}
    timings = generate(out, [world["new"] / f"{CHANGED}.toml"], log=_quiet)
    assert set(timings) == {CHANGED}
    assert _files(out / "paper-arm") == before
    assert {p: p.stat().st_mtime_ns for p in (out / "paper-arm").rglob("*")} == stamps
    index = json.loads((out / "index.json").read_text())
    assert set(index) == set(SYSTEMS)  # the other system keeps its entry
    assert set(os.listdir(out)) == {*SYSTEMS, "index.json"}
