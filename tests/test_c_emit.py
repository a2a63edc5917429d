"""Pieces of the C emitter on their own: CasADi's instruction list printed as C computes what
CasADi computes, for every operation the printer knows; the trigonometric normal form is the same
function with every sin to the first power; the printer's powers; the C prefix of a name."""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from coopgen_derive.emit.c import kernels
from coopgen_derive.emit.c import printer as c_printer
from coopgen_derive.emit.c.render import c_prefix

STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]


def _compile_kernel(kernel: kernels.Kernel, tmp_path) -> ctypes.CDLL:
    """The kernel as a shared library with one exported entry ``run(x, y, out)``."""
    body = "\n".join(f"    {line}" for line in kernel.lines)
    voids = "\n".join(f"    (void){a};" for a in kernel.unused)
    src = tmp_path / "kernel.c"
    src.write_text(
        "#include <math.h>\n"
        f"{kernel.signature}\n{{\n{voids}\n{body}\n}}\n"
        "void run(const double *x, const double *y, double *out);\n"
        "void run(const double *x, const double *y, double *out)\n"
        f"{{\n    kernel_{kernel.name}(0, 0, x, y, out);\n}}\n"
    )
    lib = tmp_path / "libkernel.so"
    cc = shutil.which("cc")
    assert cc, "needs a C compiler"
    run = subprocess.run(
        [cc, *STRICT, "-fPIC", "-shared", str(src), "-o", str(lib), "-lm"], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr + src.read_text()
    return ctypes.CDLL(str(lib))


def test_casadi_instruction_printer_computes_what_casadi_computes(tmp_path) -> None:
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
    a, b, c = x[0], x[1], x[2]  # a in (0.1, 0.9): inside every domain below
    u, w = y[0], y[1]
    exprs = [
        a + b, a - b, a * b, a / b, -a, a * a, 2 * a, 1 / b, ca.sin(c), ca.cos(c), ca.tan(a),
        ca.asin(a), ca.acos(a), ca.atan(c), ca.exp(c), ca.log(b), ca.sqrt(b), b**c, c**3,
        ca.atan2(u, w), ca.fmin(u, w), ca.fmax(u, w), ca.fabs(u), ca.floor(c), ca.ceil(c),
        ca.fmod(c, b), ca.copysign(b, u), ca.hypot(u, w), ca.sinh(c), ca.cosh(c), ca.tanh(c),
        ca.asinh(c), ca.acosh(1 + b), ca.atanh(a), ca.log1p(b), ca.expm1(c), ca.erf(c), ca.sign(u),
        ca.if_else(u < w, a, b), ca.if_else(u <= w, 1, 2), u == w, u != w,
        ca.logic_and(u < 0, w > 0), ca.logic_or(u < 0, w > 0), ca.logic_not(u < 0),
        ca.sin(c) * ca.cos(c) + ca.sin(c) ** 2,  # shared sin(c): CasADi's CSE computes it once
    ]  # fmt: skip
    out = ca.vertcat(*exprs)
    kernel = kernels.casadi_kernel("test", [("x", x), ("y", y)], [("out", out)])
    assert sum(len(re.findall(r"\bsin\(", line)) for line in kernel.lines) == 1
    lib = _compile_kernel(kernel, tmp_path)
    f = ca.Function("f", [x, y], [out])
    rng = np.random.default_rng(4)
    for _ in range(200):
        xv = np.array([rng.uniform(0.1, 0.9), rng.uniform(0.2, 2.0), rng.uniform(-2, 2)])
        yv = rng.uniform(-1, 1, 2)
        if rng.uniform() < 0.2:
            yv[1] = yv[0]  # equal: the comparisons take their other branch
        got = np.zeros(out.numel())
        lib.run(*(v.ctypes.data_as(ctypes.c_void_p) for v in (xv, yv, got)))
        ref = np.asarray(f(xv, yv), dtype=float).ravel()
        assert np.allclose(got, ref, rtol=1e-15, atol=1e-15), np.flatnonzero(~np.isclose(got, ref))


def test_casadi_kernel_rejects_a_non_sx_function() -> None:
    x = ca.MX.sym("x", 2)
    with pytest.raises((ValueError, NotImplementedError, RuntimeError)):
        kernels.casadi_kernel("bad", [("x", x)], [("out", ca.sin(x))])


def test_trig_normal_form_is_the_same_function_with_sin_to_the_first_power() -> None:
    p1, p2 = sp.symbols("p1 p2", real=True)
    s = [sp.Symbol(f"s{i}") for i in range(3)]
    c = [sp.Symbol(f"c{i}") for i in range(3)]
    # the shape derivations produce: products of rotation entries, unsimplified
    e = p1 * (s[0] ** 4 + 2 * s[0] ** 2 * c[0] ** 2 + c[0] ** 4) + p2 * (s[1] * c[2] + c[1] * s[2]) ** 2
    e += (s[2] ** 3 - s[2]) * p1 * c[1]
    nf = c_printer.trig_normal_form(e, s, c, [p1, p2])
    for si in s:
        assert sp.degree(sp.expand(nf), si) <= 1
    rng = np.random.default_rng(5)
    for _ in range(50):
        qv = rng.uniform(-np.pi, np.pi, 3)
        sub = {**{si: np.sin(v) for si, v in zip(s, qv)}, **{ci: np.cos(v) for ci, v in zip(c, qv)}}
        sub |= {p1: rng.uniform(-2, 2), p2: rng.uniform(-2, 2)}
        assert abs(float(e.subs(sub)) - float(nf.subs(sub))) < 1e-12
    assert c_printer.trig_normal_form(s[0] ** 2 + c[0] ** 2, s, c, []) == 1


def test_printer_writes_small_powers_as_products() -> None:
    x, y = sp.symbols("x y")
    printer = c_printer.KernelPrinter({x: "x[0]", y: "y[0]"})
    assert printer.doprint(x**2) == "x[0]*x[0]"
    assert printer.doprint((x + y) ** 3) == "(x[0] + y[0])*(x[0] + y[0])*(x[0] + y[0])"
    assert printer.doprint(x**-2) == "1.0/(x[0]*x[0])"
    assert printer.doprint(x**7) == "pow(x[0], 7)"
    assert printer.doprint(sp.sqrt(x)) == "sqrt(x[0])"
    with pytest.raises(ValueError, match="symbol z has no C name"):
        printer.doprint(sp.Symbol("z"))


def test_c_prefix() -> None:
    assert c_prefix("paper-arm") == "paper_arm"
    assert c_prefix("Facing") == "facing"
    with pytest.raises(ValueError, match="not a C identifier"):
        c_prefix("9-lives")
