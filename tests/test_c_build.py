"""The generated C (generated/c/): every file compiles with strict C99 flags, each system's library
needs no symbol but libm's and exports only its own prefix, the example builds with the generated
Makefile and runs, and the runtime's C backend compiles once into its cache."""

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

import coopgen
from coopgen.backends import c as cbackend

STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
C_ROOT = GENERATED / "c"
SYSTEMS = json.loads((GENERATED / "index.json").read_text())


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
    source = C_ROOT / system / f"{prefix}.c"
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
        text = (C_ROOT / system / f"{prefix}.h").read_text()
        meta = json.loads((GENERATED / system / "model.json").read_text())
        P = prefix.upper()
        assert f"#define {P}_N_JOINTS {meta['n_joints']}\n" in text
        assert f"#define {P}_N_PARAMS {len(meta['param_names'])}\n" in text
        assert meta["source"] in text and meta["source_sha256"] in text and "Do not edit" in text
        for fn in cbackend.FUNCTIONS.values():
            assert re.search(rf"\bint {prefix}_{fn[0]}\(", text), fn[0]
        for fn in ("adaptive_step", "robust_step"):
            assert re.search(rf"\bint {prefix}_{fn}\(", text), fn


def test_sympy_form_computes_sin_and_cos_once_per_call() -> None:
    """In a source emitted from sympy, the expression kernels read sin/cos from their s[], c[]
    arguments; each public function fills each entry at most once."""
    for system in SYSTEMS:
        prefix = _prefix(system)
        meta = json.loads((GENERATED / system / "model.json").read_text())
        if meta["c"]["form"] != "sympy":
            continue
        text = (C_ROOT / system / f"{prefix}.c").read_text()
        bodies = re.split(r"\n(?=static |int )", text)
        for body in bodies:
            if body.startswith("static void kernel_"):
                assert not re.search(r"\b(sin|cos)\(", body), body[:200]
            elif body.startswith(f"int {prefix}_"):
                calls = re.findall(r"\b(sin|cos)\(q\[(\d+)\]\)", body)
                assert len(calls) == len(set(calls)), body[:200]
                assert len(calls) == len(re.findall(r"\b(?:sin|cos)\(", body))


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


def test_makefile_builds_libraries_and_example_which_runs(tmp_path, libm_symbols) -> None:
    before = sorted(p.relative_to(C_ROOT) for p in C_ROOT.rglob("*"))
    build = tmp_path / "build"
    _run(["make", "-s", "-C", str(C_ROOT), f"BUILD={build}", f"CFLAGS={' '.join(STRICT)}", f"CC={_cc()}"])
    assert sorted(p.relative_to(C_ROOT) for p in C_ROOT.rglob("*")) == before, "make wrote into generated/c"
    for system in SYSTEMS:
        lib = build / f"lib{_prefix(system)}.a"
        assert lib.is_file()
        assert _undefined(lib) <= libm_symbols
    run = subprocess.run([str(build / "example")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    printed = _parse_example(run.stdout)
    assert sorted(printed) == sorted(SYSTEMS)
    for system, values in printed.items():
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
        cbackend.CompilerError, match=r"needs a C compiler: 'no-such-c-compiler' is not on the PATH"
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


def test_readme_snippet_builds_and_prints_the_regressor(tmp_path) -> None:
    """The C of generated/c/README.md, compiled against the paper arm's source, prints the entry
    of Y that the CasADi backend computes."""
    text = (C_ROOT / "README.md").read_text()
    snippet = text.split("```c\n", 1)[1].split("```", 1)[0]
    app = tmp_path / "app.c"
    app.write_text(snippet)
    exe = tmp_path / "app"
    source = C_ROOT / "paper-arm" / "paper_arm.c"
    _run([_cc(), *STRICT, "-I", str(source.parent), str(app), str(source), "-o", str(exe), "-lm"])
    printed = float(_run([str(exe)]).stdout.split("=")[1])
    q, qd = [0.3, 0.5, -0.7], [0.1, -0.2, 0.3]
    expected = coopgen.load_model("paper-arm").Y(q, qd, qd, [0, 0, 0])[1, 5]
    assert abs(printed - expected) <= 1e-5 * abs(expected)  # printed with %g: 6 digits
