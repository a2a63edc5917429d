"""Per-call time of H, forward dynamics and the regressor: the generated C (a tight C loop and
through ctypes), the CasADi backend, Pinocchio on the same arm, and sympy's lambdify, in one run.

    .venv/bin/python bench/bench_dynamics.py [--system paper-arm] [--seconds 0.3]

Every engine is first checked against the C at one state (same arm, same parameters), so the
figures compare equal work. Times are the best of several repeats, per call, over a fixed set of
random states; the Python-level rows include the call overhead a Python user pays.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]  # the Pinocchio twin lives with the tests

import coopgen  # noqa: E402

FUNCTIONS = ("H", "forward_dynamics", "Y")
STATES = 256
HERE = Path(__file__).resolve().parent


def pinocchio_loop(name: str, seconds: float) -> tuple[dict[str, float], np.ndarray] | None:
    """Pinocchio's C++ in the same tight loop, built against the headers and library of the
    installed ``pin`` wheel (and the Eigen headers CasADi ships); None when they are not there.
    The build takes about a minute; the binary is cached."""
    import hashlib
    import importlib.util

    from coopgen_derive.describe.arm import load_arm

    cxx = shutil.which(os.environ.get("CXX", "c++"))
    site = Path(importlib.util.find_spec("casadi").origin).parent.parent
    prefix, eigen = site / "cmeel.prefix", site / "casadi" / "include" / "eigen3"
    if cxx is None or not (prefix / "include" / "pinocchio").is_dir() or not eigen.is_dir():
        return None
    desc = load_arm(ROOT / "derivation" / "models" / f"{name}.toml")
    joints, bodies = [], []
    for link in desc.links:
        j = [desc.numeric(x) for x in link.joint_origin] + list(link.joint_rpy) + list(link.joint_axis)
        joints.append("{" + ", ".join(repr(float(x)) for x in j) + "}")
        i = {k: desc.numeric(v) for k, v in link.inertia.items()}
        b = [desc.numeric(link.mass)] + [desc.numeric(x) for x in link.com]
        b += [i["xx"], i["xy"], i["xz"], i["yy"], i["yz"], i["zz"]]
        bodies.append("{" + ", ".join(repr(float(x)) for x in b) + "}")
    text = (
        (HERE / "pinocchio_loop.cpp.in")
        .read_text()
        .replace("@JOINTS@", ", ".join(joints))
        .replace("@BODIES@", ", ".join(bodies))
    )
    text = text.replace("@NJ@", str(len(joints))).replace("@G@", repr(float(desc.gravity)))
    text = text.replace("@STATES@", str(STATES))
    flags = ["-O2", "-std=c++17", "-DNDEBUG", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS"]
    # the compile definitions pinocchio's CMake package exports
    flags += ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30"]
    flags += ["-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]
    key = hashlib.sha256((text + " ".join(flags) + str(prefix)).encode()).hexdigest()[:16]
    from coopgen.backends.c import cache_root

    exe = cache_root() / f"bench-pinocchio-{key}" / "harness"
    if not exe.exists():
        exe.parent.mkdir(parents=True, exist_ok=True)
        src = exe.parent / "harness.cpp"
        src.write_text(text)
        print("building the Pinocchio C++ loop (about a minute, once) ...", file=sys.stderr)
        lib = prefix / "lib"
        cmd = [cxx, *flags, "-I", str(prefix / "include"), "-I", str(eigen), str(src), "-o", str(exe)]
        cmd += [f"-L{lib}", "-lpinocchio_default", f"-Wl,-rpath,{lib}"]
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode != 0:
            print(f"Pinocchio C++ loop: build failed, skipped:\n{run.stderr[-2000:]}", file=sys.stderr)
            return None
    out = subprocess.run([str(exe), str(seconds)], check=True, capture_output=True, text=True).stdout
    rows = [line.split() for line in out.splitlines()]
    check = np.array([float(x) for x in rows[0][1:]])
    return {r[0]: float(r[1]) for r in rows[1:]}, check


def best_per_call(fn: Callable[[int], object], seconds: float) -> float:
    """Best of 7 repeats of the mean time per call, ``fn(i)`` cycling over the states."""
    calls = 16
    while True:
        t0 = time.perf_counter()
        for i in range(calls):
            fn(i % STATES)
        if time.perf_counter() - t0 > seconds / 7:
            break
        calls *= 2
    best = np.inf
    for _ in range(7):
        t0 = time.perf_counter()
        for i in range(calls):
            fn(i % STATES)
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def c_loop(model: coopgen.Model, seconds: float) -> dict[str, float]:
    cc = shutil.which(os.environ.get("CC", "cc"))
    if cc is None:
        raise SystemExit("the C loop needs a C compiler (cc)")
    prefix = model.backend.prefix
    header = model.folder / model.info.c.header
    text = (
        (HERE / "c_loop.c.in")
        .read_text()
        .replace("@HEADER@", header.name)
        .replace("@P@", prefix.upper())
        .replace("@p@", prefix)
    )
    text = text.replace("@STATES@", str(STATES))
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "harness.c"
        src.write_text(text)
        exe = Path(tmp) / "harness"
        subprocess.run(
            [
                cc,
                "-std=c99",
                "-O2",
                "-I",
                str(header.parent),
                str(src),
                str(header.with_suffix(".c")),
                "-o",
                str(exe),
                "-lm",
            ],
            check=True,
        )
        out = subprocess.run([str(exe), str(seconds)], check=True, capture_output=True, text=True).stdout
    return {line.split()[0]: float(line.split()[1]) for line in out.splitlines()}


def pinocchio_arm(name: str):
    """The arm of a description, built in Pinocchio from its geometry."""
    from pinocchio_twin import pinocchio_model

    return pinocchio_model(ROOT / "derivation" / "models" / f"{name}.toml")


def lambdified(model: coopgen.Model):
    """sympy's lambdify (numpy, with CSE) of the derived H, C q' + G and Y; None when the system
    has no sympy form."""
    import sympy as sp
    from coopgen_derive.generate import MODELS, derive

    arms = model.info.cooperative.arms if model.info.cooperative else []
    needed = [arm.system for arm in arms] + [model.name]
    derived: dict = {}
    for name in dict.fromkeys(needed):
        s = derive(MODELS / f"{name}.toml", derived)
        derived[s.name] = s
    s = derived[model.name]
    if not isinstance(s.H, sp.MatrixBase):
        return None
    H = sp.lambdify([s.q, s.pi], s.H, "numpy", cse=True)
    h = sp.lambdify([s.q, s.qd, s.pi], s.C * sp.Matrix(s.qd) + s.G, "numpy", cse=True)
    Y = sp.lambdify([s.q, s.qd, s.v, s.a], s.Y, "numpy", cse=True)
    return H, h, Y


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--system", default="paper-arm")
    parser.add_argument("--seconds", type=float, default=0.3, help="time per measurement")
    parser.add_argument(
        "--quick", action="store_true", help="that it runs: tiny measurements, no Pinocchio C++ build"
    )
    args = parser.parse_args(argv)
    if args.quick:
        args.seconds = 0.005
    os.environ.setdefault("PYTHONHASHSEED", "0")

    cas = coopgen.load_model(args.system)
    cee = coopgen.load_model(args.system, backend="c")
    n = cas.n
    pi = cas.param_sets["nominal"]
    rng = np.random.default_rng(1)
    q, qd, v, a = (rng.uniform(-3, 3, (STATES, n)) for _ in range(4))
    tau = rng.uniform(-20, 20, (STATES, n))

    engines: dict[str, dict[str, Callable[[int], object]]] = {}
    call_c, call_ca = cee.backend.call, cas.backend.call
    engines["C, ctypes"] = {
        "H": lambda i: call_c("H", q[i], pi),
        "forward_dynamics": lambda i: call_c("forward_dynamics", q[i], qd[i], tau[i], pi),
        "Y": lambda i: call_c("Y", q[i], qd[i], v[i], a[i]),
    }
    engines["CasADi backend"] = {
        "H": lambda i: call_ca("H", q[i], pi),
        "forward_dynamics": lambda i: call_ca("forward_dynamics", q[i], qd[i], tau[i], pi),
        "Y": lambda i: call_ca("Y", q[i], qd[i], v[i], a[i]),
    }
    pin_ok = cas.kind == "arm"
    if pin_ok:
        import pinocchio as pin

        pm, pd = pinocchio_arm(args.system)
        engines["Pinocchio, Python"] = {
            "H": lambda i: pin.crba(pm, pd, q[i]),
            "forward_dynamics": lambda i: pin.aba(pm, pd, q[i], qd[i], tau[i]),
            "Y": lambda i: pin.computeJointTorqueRegressor(pm, pd, q[i], qd[i], a[i]),
        }
    lam = lambdified(cas)
    if lam is not None:
        lam_H, lam_h, lam_Y = lam
        engines["sympy lambdify"] = {
            "H": lambda i: lam_H(q[i], pi),
            "forward_dynamics": lambda i: np.linalg.solve(
                lam_H(q[i], pi), tau[i] - lam_h(q[i], qd[i], pi)[:, 0]
            ),
            "Y": lambda i: lam_Y(q[i], qd[i], v[i], a[i]),
        }

    # same work: every engine reproduces the C at a state before it is timed
    k = 3
    ref = {f: np.asarray(engines["C, ctypes"][f](k), dtype=float) for f in FUNCTIONS}
    for name, fns in engines.items():
        for f in FUNCTIONS:
            got = np.asarray(fns[f](k), dtype=float)
            if name.startswith("Pinocchio") and f == "H":
                got = np.triu(got) + np.triu(got, 1).T  # crba fills the upper triangle
            if name.startswith("Pinocchio") and f == "Y":
                # Pinocchio's regressor is Y(q, q', q', q'') in the standard parameters
                got = got @ np.concatenate(
                    [pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)]
                )
                want = cee.inverse_dynamics(q[k], qd[k], a[k], pi)
            else:
                want = ref[f]
            got = got.reshape(want.shape)
            if not np.allclose(got, want, rtol=1e-9, atol=1e-9):
                raise SystemExit(f"{name} {f} differs from the C:\n{got}\nvs\n{want}")

    times = {"C, loop": c_loop(cee, args.seconds)}
    if pin_ok and not args.quick:
        loop = pinocchio_loop(args.system, args.seconds)
        if loop is not None:
            pin_times, pin_H = loop
            q0 = 0.3 - 0.2 * np.arange(n)
            if not np.allclose(pin_H.reshape(n, n), cee.H(q0, pi), rtol=1e-9, atol=1e-12):
                raise SystemExit("the Pinocchio C++ model differs from the C at q0")
            times["Pinocchio C++, loop"] = pin_times
    for name, fns in engines.items():
        times[name] = {f: best_per_call(fns[f], args.seconds) for f in FUNCTIONS}
    print(report(args.system, times, pin_ok, "sympy lambdify" in engines))
    return 0


def report(system: str, times: dict[str, dict[str, float]], pin_ok: bool, lam_ok: bool) -> str:
    cpu = platform.processor() or platform.machine()
    lines = [
        f"system {system!r}, per call (best of 7), {cpu}, Python {platform.python_version()}",
        "",
        "| engine | H | forward dynamics | regressor Y |",
        "|---|---|---|---|",
    ]
    for name, t in times.items():
        lines.append(f"| {name} | " + " | ".join(_fmt(t[f]) for f in FUNCTIONS) + " |")
    bases = [b for b in ("Pinocchio C++, loop", "Pinocchio, Python") if b in times]
    for base in bases + (["sympy lambdify"] if lam_ok else []):
        lines += [
            "",
            f"time / {base} (below 1: faster than {base})",
            "",
            "| engine | H | forward dynamics | regressor Y |",
        ]
        lines.append("|---|---|---|---|")
        for name, t in times.items():
            if name != base:
                lines.append(
                    f"| {name} | " + " | ".join(f"{t[f] / times[base][f]:.3g}" for f in FUNCTIONS) + " |"
                )
    return "\n".join(lines)


def _fmt(seconds: float) -> str:
    if seconds < 1e-6:
        return f"{seconds * 1e9:.0f} ns"
    return f"{seconds * 1e6:.2f} us"


if __name__ == "__main__":
    raise SystemExit(main())
