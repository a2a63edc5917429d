# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 5. From the generated C: the regressor on an embedded target and from Python
#
# `make generate` writes, for every system, a C99 header and source in `generated/<system>/c/`:
# no heap, no dependency beyond libm, every function returning 0 or a negative code on a non-finite
# input. This notebook calls the cooperative system's regressor $Y_r(q, \dot q, v, a)$ (the
# function both controllers evaluate at every control step) three ways: from a small C program
# compiled here with the system's `cc`, from Python through the C library (`backend="c"`), and from
# Python through the CasADi functions (the default backend), and times each. All three must give the
# same matrix.

# %%
import os
import re
import shutil
import subprocess
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
from coopgen_derive.notebooks.render import markdown, table

import coopgen

t_start = time.perf_counter()
SYSTEM = "paper"
model = coopgen.load_model(SYSTEM)
prefix = model.info.c.prefix
PREFIX = prefix.upper()
header, source = model.folder / model.info.c.header, model.folder / model.info.c.source
c_dir = header.parent
cc = os.environ.get("CC") or shutil.which("cc")
print(f"{model}; C sources in {c_dir.relative_to(model.folder.parent.parent)}; compiler {cc}")

# %% [markdown]
# ## The C API of the regressor
#
# The header documents every argument's length and units; here is the regressor's entry, read
# from the generated header:

# %%
text = header.read_text()
block = re.search(rf"/\*\n \* {prefix}_regressor:.*?\*/\n[^;]*;", text, re.S)
assert block is not None
markdown(f"```c\n{block.group(0)}\n```")
macros = re.findall(rf"#define {PREFIX}_(N_JOINTS|N_PARAMS) (\d+)", text)
markdown(", ".join(f"`{PREFIX}_{k} = {val}`" for k, val in macros))
assert dict(macros) == {"N_JOINTS": str(model.n), "N_PARAMS": str(model.n_params)}

# %% [markdown]
# ## Calling it from C
#
# The whole program an embedded user writes: include the header, fill four arrays, call. The
# version below also reads the state from its command line and times a loop of calls.

# %%
program = f"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "{prefix}.h"

int main(int argc, char **argv)
{{
    double x[4 * {PREFIX}_N_JOINTS], Y[{PREFIX}_N_JOINTS * {PREFIX}_N_PARAMS];
    const double *q = x, *qd = x + {PREFIX}_N_JOINTS, *v = x + 2 * {PREFIX}_N_JOINTS;
    const double *a = x + 3 * {PREFIX}_N_JOINTS;
    struct timespec t0, t1;
    long i, calls = 200000;
    double sink = 0.0;
    if (argc != 1 + 4 * {PREFIX}_N_JOINTS) return 2;
    for (i = 0; i < 4 * {PREFIX}_N_JOINTS; ++i) x[i] = strtod(argv[i + 1], NULL);

    if ({prefix}_regressor(q, qd, v, a, Y) != 0) return 1;
    for (i = 0; i < {PREFIX}_N_JOINTS * {PREFIX}_N_PARAMS; ++i) printf("%.17g\\n", Y[i]);

    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (i = 0; i < calls; ++i) {{
        x[0] += 1e-9; /* a new state each call */
        {prefix}_regressor(q, qd, v, a, Y);
        sink += Y[0];
    }}
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("ns_per_call %.1f\\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / calls);
    return sink == 12345.678; /* keeps the loop from being optimised away */
}}
"""
markdown(f"```c{program}```")

# %%
work = Path(tempfile.mkdtemp(prefix="coopgen-nb5-"))
(work / "main.c").write_text(program)
command = [
    cc,
    "-std=c99",
    "-pedantic",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-O2",
    "-I",
    str(c_dir),
    str(work / "main.c"),
    str(source),
    "-lm",
    "-o",
    str(work / "regressor_demo"),
]
build = subprocess.run(command, capture_output=True, text=True)
print(" ".join(Path(c).name if i else c for i, c in enumerate(command)))
assert build.returncode == 0, build.stderr

rng = np.random.default_rng(11)
q0 = np.array(model.info.cooperative.arms[0].q_nominal)
state = [q0 + rng.uniform(-0.3, 0.3, model.n), *rng.uniform(-1, 1, (3, model.n))]
run = subprocess.run(
    [str(work / "regressor_demo"), *[repr(float(x)) for x in np.concatenate(state)]],
    capture_output=True,
    text=True,
)
assert run.returncode == 0, run.stderr
lines = run.stdout.split()
Y_c = np.array([float(x) for x in lines[: model.n * model.n_params]]).reshape(model.n, model.n_params)
ns_c = float(lines[lines.index("ns_per_call") + 1])
print(f"Y from the C program ({model.n} x {model.n_params}):")
print(np.array2string(Y_c, precision=4, suppress_small=True, max_line_width=120))

# %% [markdown]
# ## Calling it from Python
#
# The same C, compiled once into a shared library in a cache folder, serves the `Model` API with
# `backend="c"`; the default backend evaluates the saved CasADi functions. On the C backend
# `Model.Y` goes through a small compiled extension that hands the arrays to the C, whose own checks
# (finiteness) stand in for Python's; `model.backend.call` is the ctypes call. A stack of states is
# one call.

# %%
model_c = coopgen.load_model(SYSTEM, backend="c")
Y_py_c = model_c.Y(*state)
Y_py_casadi = model.Y(*state)


def per_call_us(f, number: int = 2000) -> float:
    return min(timeit.repeat(f, number=number, repeat=3)) / number * 1e6


timings = {
    "C program, in-process loop": ns_c / 1000,
    'Python, Model.Y, backend="c" (extension)': per_call_us(lambda: model_c.Y(*state)),
    'Stack of 1000 states from Python, Model.Y, backend="c", per state': per_call_us(
        lambda: model_c.Y(*[np.tile(x, (1000, 1)) for x in state]), 20
    )
    / 1000,
    'Python, backend.call("Y"), backend="c" (ctypes)': per_call_us(lambda: model_c.backend.call("Y", *state)),
    'Python, Model.Y, backend="casadi"': per_call_us(lambda: model.Y(*state)),
    'Python, backend.call("Y"), backend="casadi"': per_call_us(lambda: model.backend.call("Y", *state)),
}
table(["regressor call", "time per call (us)"], [[k, f"{t:.3g}"] for k, t in timings.items()])

# %%
c_us = timings["C program, in-process loop"]
fastest_py = min(t for k, t in timings.items() if k.startswith("Python"))
markdown(
    f"The C function itself takes {c_us:.2g} us here; the fastest call from Python takes "
    f"{fastest_py:.2g} us, {fastest_py / c_us:.0f} times as long. From Python the price is the call "
    "boundary (the extension, ctypes or CasADi's dispatch, and the argument checks of `Model`), not "
    "the arithmetic; a stack spreads it over its rows (then a state costs about what the C loop "
    "takes). That is why the simulator never calls the "
    "regressor from Python in its inner loop: the whole closed loop runs in one call of the system's "
    "C simulator (`<prefix>_simulate_<controller>`)."
)
assert c_us < fastest_py

# %% [markdown]
# ## All three agree
#
# The regressor from the C program, from the C library and from CasADi must be the same matrix,
# and the two backends must agree at many random states; `Y pi` must reproduce the generated
# inverse dynamics.

# %%
scale = max(1.0, float(np.max(np.abs(Y_py_casadi))))
assert np.max(np.abs(Y_c - Y_py_casadi)) <= 1e-12 * scale
assert np.max(np.abs(Y_py_c - Y_py_casadi)) <= 1e-12 * scale
worst = 0.0
for _ in range(200):
    s = [q0 + rng.uniform(-0.3, 0.3, model.n), *rng.uniform(-2, 2, (3, model.n))]
    Yc, Yk = model_c.Y(*s), model.Y(*s)
    worst = max(worst, float(np.max(np.abs(Yc - Yk)) / max(1.0, np.max(np.abs(Yk)))))
    pi = model.param_sets["table2"]
    Y_id = model.Y(s[0], s[1], s[1], s[3])  # v = q': the regressor of the inverse dynamics
    assert np.allclose(Y_id @ pi, model.inverse_dynamics(s[0], s[1], s[3], pi), rtol=0, atol=1e-12)
print(
    f"C program vs CasADi: {np.max(np.abs(Y_c - Y_py_casadi)):.1e}; C library vs CasADi over 200 "
    f"states: {worst:.1e} (relative)"
)
assert worst <= 1e-12
shutil.rmtree(work)
print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")
