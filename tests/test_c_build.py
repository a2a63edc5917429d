"""The generated C (generated/<system>/c/): every file compiles with strict C99 flags, each system's
library needs no symbol but libm's and exports only its own prefix, each system's example builds with
its generated Makefile and runs, and the runtime's C backend compiles once into its cache."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import GENERATED
from coopgen_derive.emit.c.kernels import KERNELS as SYMPY_KERNELS

import coopgen
from coopgen.backends import c_library
from coopgen.contract import FUNCTIONS
from coopgen.control import CONTROLLERS

STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
SYSTEMS = json.loads((GENERATED / "index.json").read_text())


def _c_dir(system: str) -> Path:
    return GENERATED / system / "c"


def _prefix(system: str) -> str:
    return system.replace("-", "_")


def _cc() -> str:
    cc = shutil.which(os.environ.get("CC", "cc"))
    assert cc, "the C tests need a C compiler (cc on the PATH, or CC)"
    return cc


def _run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    run = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert run.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{run.stdout}\n{run.stderr}"
    return run


@pytest.fixture(scope="module")
def libm_symbols() -> set[str]:
    """Every symbol the C library libm defines (from its shared object, versions stripped)."""
    path = _run([_cc(), "-print-file-name=libm.so.6"]).stdout.strip()
    assert Path(path).is_file(), f"cannot find libm.so.6 (the compiler says {path!r})"
    out = _run(["nm", "-D", "--defined-only", path]).stdout
    names = {line.split()[-1].split("@")[0] for line in out.splitlines() if len(line.split()) >= 3}
    assert {"sin", "cos", "sqrt"} <= names
    return names


def _undefined(obj: Path) -> set[str]:
    lines = [line.split() for line in _run(["nm", "-u", str(obj)]).stdout.splitlines()]
    return {parts[1] for parts in lines if len(parts) == 2 and parts[0] == "U"}


@pytest.mark.parametrize("system", sorted(SYSTEMS))
def test_system_source_compiles_strictly_and_needs_only_libm(system, tmp_path, libm_symbols) -> None:
    prefix = _prefix(system)
    source = _c_dir(system) / f"{prefix}.c"
    obj = tmp_path / f"{prefix}.o"
    run = _run([_cc(), *STRICT, "-c", str(source), "-o", str(obj)])
    assert run.stderr == "", run.stderr
    undefined = _undefined(obj)
    assert undefined <= libm_symbols, f"{source}: needs {sorted(undefined - libm_symbols)}, not in libm"
    # the library's namespace: every global symbol it defines carries the system's prefix
    defined = _run(["nm", "-g", "--defined-only", str(obj)]).stdout.split("\n")
    names = [line.split()[-1] for line in defined if line.strip()]
    assert names and all(n.startswith(f"{prefix}_") for n in names), names


def test_header_declares_the_api_and_sizes() -> None:
    for system in SYSTEMS:
        prefix = _prefix(system)
        text = (_c_dir(system) / f"{prefix}.h").read_text()
        meta = json.loads((GENERATED / system / "model.json").read_text())
        P = prefix.upper()
        assert f"#define {P}_N_JOINTS {meta['n_joints']}\n" in text
        assert f"#define {P}_N_PARAMS {len(meta['param_names'])}\n" in text
        assert meta["source"] in text and meta["source_sha256"] in text and "Do not edit" in text
        for spec in FUNCTIONS.values():
            if spec.kinds == ("cell",):
                continue  # a cell's own functions (tests/test_cell_c.py)
            declared = re.search(rf"\bint {prefix}_{spec.c_name}\(", text) is not None
            assert declared == (spec.in_c and spec.name in meta["functions"]), spec.c_name
        for ctrl in CONTROLLERS.values():
            assert re.search(rf"\bint {prefix}_{ctrl.step.c_name}\(", text), ctrl.step.c_name
            assert re.search(rf"\bint {prefix}_{ctrl.simulation.c_name}\(", text), ctrl.simulation.c_name


def test_sympy_form_computes_sin_and_cos_once_per_call() -> None:
    """In a source emitted from sympy, the expression kernels read sin/cos from their s[], c[]
    arguments; each public function fills each entry at most once. (A kernel printed from a CasADi
    Function, such as the paper's printed regressor, computes its own.)"""
    for system in SYSTEMS:
        prefix = _prefix(system)
        meta = json.loads((GENERATED / system / "model.json").read_text())
        if meta["c"]["form"] != "sympy":
            continue
        text = (_c_dir(system) / f"{prefix}.c").read_text()
        bodies = re.split(r"\n(?=static |int )", text)
        checked = 0
        for body in bodies:
            kernel = re.match(r"static void kernel_(\w+)\(", body)
            if kernel and kernel.group(1) in SYMPY_KERNELS:
                assert not re.search(r"\b(sin|cos)\(", body), body[:200]
                checked += 1
            elif body.startswith(f"int {prefix}_"):
                calls = re.findall(r"\b(sin|cos)\(q\[(\d+)\]\)", body)
                assert len(calls) == len(set(calls)), body[:200]
                assert len(calls) == len(re.findall(r"\b(?:sin|cos)\(", body))
        assert checked == len(SYMPY_KERNELS), system


def _parse_example(stdout: str) -> dict[str, dict[str, list[float]]]:
    out: dict[str, dict[str, list[float]]] = {}
    current = None
    for line in stdout.splitlines():
        if line.startswith("system "):
            current = out.setdefault(line.split()[1], {})
        elif current is not None and " = " in line:
            key, value = line.strip().split(" = ", 1)
            try:
                current[key] = [float(x) for x in value.split()]
            except ValueError:
                pass
        elif current is not None and "returns" in line:
            current["nan_code"] = [float(line.split()[-1])]
    return out


@pytest.mark.parametrize("system", sorted(SYSTEMS))
def test_makefile_builds_the_library_and_example_which_runs(system, tmp_path, libm_symbols) -> None:
    folder = _c_dir(system)
    before = sorted(p.relative_to(folder) for p in folder.rglob("*"))
    build = tmp_path / "build"
    _run(["make", "-s", "-C", str(folder), f"BUILD={build}", f"CFLAGS={' '.join(STRICT)}", f"CC={_cc()}"])
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == before, f"make wrote into {folder}"
    lib = build / f"lib{_prefix(system)}.a"
    assert lib.is_file()
    assert _undefined(lib) <= libm_symbols
    run = subprocess.run([str(build / "example")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    printed = _parse_example(run.stdout)
    assert sorted(printed) == [system]
    values = printed[system]
    model = coopgen.load_model(system)
    q = np.array(values["q"])
    H = np.array(values["H"]).reshape(model.n, model.n)
    ref = model.H(q)
    assert np.max(np.abs(H - ref)) <= 1e-12 * np.max(np.abs(ref)), system
    tau = model.inverse_dynamics(q, 0.1 * np.arange(1, model.n + 1), 0.5 - 0.25 * np.arange(model.n))
    assert np.allclose(values["tau"], tau, rtol=1e-12, atol=0), system
    assert values["nan_code"] == [-1.0]


def test_backend_builds_once_into_its_cache(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("COOPGEN_CACHE", str(tmp_path / "cache"))
    first = coopgen.load_model("paper-arm", backend="c")
    lib = first.backend.library_path
    assert lib.is_file() and tmp_path / "cache" in lib.parents
    stamp = lib.stat().st_mtime_ns
    second = coopgen.load_model("paper-arm", backend="c")
    assert second.backend.library_path == lib and lib.stat().st_mtime_ns == stamp
    assert len(list((tmp_path / "cache").iterdir())) == 1
    q = [0.3, -0.4, 0.9]
    assert np.array_equal(first.H(q), second.H(q))
    assert repr(second) == "Model('paper-arm', n=3, params=8, backend='c')"


def test_backend_without_a_compiler_says_so(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("COOPGEN_CACHE", str(tmp_path / "empty-cache"))
    monkeypatch.setenv("CC", "no-such-c-compiler")
    with pytest.raises(
        c_library.CompilerError, match=r"needs a C compiler: 'no-such-c-compiler' is not on the PATH"
    ):
        coopgen.load_model("paper-arm", backend="c")
    assert not (tmp_path / "empty-cache").exists() or not any((tmp_path / "empty-cache").rglob("*.so"))


def test_backend_calls_from_threads_do_not_interfere() -> None:
    from concurrent.futures import ThreadPoolExecutor

    model = coopgen.load_model("paper-arm", backend="c")
    rng = np.random.default_rng(3)
    qs = rng.uniform(-3, 3, (400, 3))
    serial = [model.backend.call("Y", q, q, -q, 2 * q) for q in qs]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda q: model.backend.call("Y", q, q, -q, 2 * q), qs))
    assert all(np.array_equal(a, b) for a, b in zip(serial, threaded))


@pytest.mark.parametrize("system", sorted(SYSTEMS))
def test_readme_snippet_builds_and_prints_the_regressor(system, tmp_path) -> None:
    """The C of each system's c/README.md, compiled against its source, prints the first row of Y
    that the CasADi backend computes."""
    folder = _c_dir(system)
    text = (folder / "README.md").read_text()
    snippet = text.split("```c\n", 1)[1].split("```", 1)[0]
    app = tmp_path / "app.c"
    app.write_text(snippet)
    exe = tmp_path / "app"
    source = folder / f"{_prefix(system)}.c"
    _run([_cc(), *STRICT, "-I", str(folder), str(app), str(source), "-o", str(exe), "-lm"])
    printed = np.array([float(x) for x in _run([str(exe)]).stdout.split()])
    model = coopgen.load_model(system)
    q = np.array([float(x) for x in snippet.split("q[", 1)[1].split("{", 1)[1].split("}", 1)[0].split(",")])
    qd, a = np.zeros(model.n), np.zeros(model.n)
    qd[0], a[0] = 0.5, 1.0
    expected = model.Y(q, qd, qd, a)[0]
    assert np.any(expected != 0)
    assert np.allclose(printed, expected, rtol=1e-15, atol=1e-15 * np.abs(expected).max())
