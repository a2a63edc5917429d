"""The tape's C: every kernel of an arm compiles with ``cc -std=c99 -pedantic -Wall -Wextra -Werror
-O2`` and computes what the tape's CasADi Function computes, to 1e-12 of the largest magnitude; the
source has sin and cos once per joint it reads, no pow(), and stays under 5000 lines for Panda.
"""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import robots
from coopgen_derive.derive.recursive import recursive_forms
from coopgen_derive.derive.tape_compact import compact
from coopgen_derive.describe.arm import load_arm
from coopgen_derive.emit.c.tape_printer import c_kernel, c_source
from coopgen_derive.emit.casadi.tape_printer import evaluate_batch, tape_function

MODELS = Path(__file__).resolve().parent.parent / "derivation" / "models"
KERNELS = [
    ("mass_matrix", ["H"]),
    ("coriolis_matrix", ["C"]),
    ("gravity", ["G"]),
    ("regressor", ["Y"]),
    ("dynamics", ["H", "h"]),
    ("inverse_dynamics", ["tau"]),
    ("forward_dynamics", ["qdd"]),
    ("tool_position", ["p"]),
    ("tool_rotation", ["R"]),
    ("tool_jacobian", ["J"]),
    ("tool_jdot_qd", ["Jdot_qd"]),
]
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")


@cache
def forms_of(name: str):
    if name in ("panda", "mixed_chain"):
        return recursive_forms(getattr(robots, name)().desc)
    return recursive_forms(load_arm(MODELS / f"{name}.toml"))


def build(tmp: Path, name: str, shrink: bool, trig: str = "compute"):
    forms = forms_of(name)
    kernels = []
    for kname, outs in KERNELS:
        prog = forms.program(*outs)
        kernels.append(
            (
                kname,
                outs,
                c_kernel(compact(prog) if shrink else prog, kname, forms.signature(*outs), outs, trig),
            )
        )
    source = c_source([k for _, _, k in kernels])
    src, lib = tmp / f"{name}.c", tmp / f"lib{name}.so"
    src.write_text(source)
    run = subprocess.run(
        ["cc", *STRICT, "-shared", "-fPIC", str(src), "-o", str(lib), "-lm"], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return forms, kernels, source, ctypes.CDLL(str(lib))


def call(
    lib, kname: str, forms, ins: list[np.ndarray], outs: list[str], trig_arrays=None
) -> list[np.ndarray]:
    prog = forms.program(*outs)
    buffers = [np.zeros(prog.outputs[o].rows * prog.outputs[o].cols) for o in outs]
    args = [np.ascontiguousarray(x, dtype=float) for x in (trig_arrays or []) + ins]
    ptr = ctypes.POINTER(ctypes.c_double)
    fn = getattr(lib, kname)
    fn.restype = None
    fn(*[a.ctypes.data_as(ptr) for a in args + buffers])
    return [b.reshape(prog.outputs[o].rows, prog.outputs[o].cols) for b, o in zip(buffers, outs)]


def inputs(forms, rng) -> dict[str, np.ndarray]:
    n = forms.n
    out = {k: rng.uniform(-3, 3, n) for k in ("q", "qd", "v", "a", "qdd", "tau")}
    out["pi"] = np.asarray(forms.nominal) * rng.uniform(0.5, 1.5, len(forms.nominal))
    return out


@pytest.mark.parametrize(
    ("name", "shrink"),
    [
        ("panda", False),
        ("mixed_chain", False),
        ("paper-arm", True),
        ("paper-arm", False),
        ("planar-2link", True),
    ],
)
def test_c_kernels_compile_strictly_and_equal_casadi(tmp_path, name, shrink):
    forms, kernels, source, lib = build(tmp_path, name, shrink)
    rng = np.random.default_rng(5)
    worst = 0.0
    for kname, outs, kernel in kernels:
        sig = forms.signature(*outs)
        f = tape_function(forms.program(*outs), kname, sig, outs)
        for _ in range(20):
            x = inputs(forms, rng)
            ours = call(lib, kname, forms, [x[a] for a in sig], outs)
            theirs = [np.asarray(m) for m in f.call([x[a] for a in sig])]
            for o, a, b in zip(outs, ours, theirs):
                scale = max(np.abs(b).max(), 1e-300)
                err = np.abs(a - b).max() / scale
                worst = max(worst, err)
                assert err <= 1e-12, f"{kname}.{o}: relative {err:.2e}"
        body = kernel.source()
        assert "pow(" not in body
        angles = forms.program(*outs).angles
        for i in range(forms.n):
            calls = len(re.findall(rf"\b(?:sin|cos)\(q\[{i}\]\)", body))
            assert calls <= 2 and (calls > 0) == (i in angles), (kname, i, calls)
        assert len(re.findall(r"\b(?:sin|cos)\(", body)) <= 2 * len(angles)
    print(
        f"\n{name} ({'compacted' if shrink else 'as recursed'}): {source.count(chr(10))} lines, "
        f"worst {worst:.1e}"
    )
    if name == "panda":
        assert source.count("\n") < 5000


def test_kernels_reading_sin_and_cos_from_arrays(tmp_path):
    forms, kernels, _, lib = build(tmp_path, "mixed_chain", False, trig="arrays")
    rng = np.random.default_rng(6)
    x = inputs(forms, rng)
    sig = forms.signature("Y")
    ours = call(lib, "regressor", forms, [x[a] for a in sig], ["Y"], [np.sin(x["q"]), np.cos(x["q"])])[0]
    theirs = evaluate_batch(tape_function(forms.program("Y"), "Y", sig), *[x[a][None, :] for a in sig])[0]
    assert np.abs(ours - theirs).max() <= 1e-12 * np.abs(theirs).max()


def test_one_line_per_step_without_fusion():
    forms = forms_of("paper-arm")
    prog = forms.program("H")
    kernel = c_kernel(prog, "mass_matrix", forms.signature("H"), ["H"], fuse=0)
    temporaries = [line for line in kernel.body if line.startswith("const double t")]
    written = [line for line in kernel.body if line.startswith("H[")]
    # every step is a temporary, except the ones an output entry alone reads (assigned directly)
    assert len(temporaries) + sum(
        1 for line in written if not re.fullmatch(r"H\[\d+\] = -?t\d+;", line)
    ) >= len(prog.steps)
    assert len(temporaries) <= len(prog.steps)
