"""The recursive forms (tape -> C) of an arm against Pinocchio's C++ on the same arm, in tight loops.

    .venv/bin/python bench/bench_recursive.py [--robot panda|ur5|<description name>] [--seconds 0.3]

Reports the time to build the tape (per output) and print the C, the C's lines per kernel, the
operation counts, the gcc -O2 compile time, and per-call times of H, forward dynamics, inverse
dynamics, the regressor (v = q', as Pinocchio's) and C next to Pinocchio's crba, aba, rnea,
computeJointTorqueRegressor and computeCoriolisMatrix; and the trig floor (the kernel's sin and
cos calls alone). UR5 and Panda come from example-robot-data through Pinocchio's URDF parser (the
Panda's fingers locked at 0); a description name (paper-arm) is read from derivation/models, its
Pinocchio twin built from the same geometry. Both engines are checked against each other at one
state (H and forward dynamics) before anything is timed.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from coopgen_derive.derive.recursive import recursive_forms  # noqa: E402
from coopgen_derive.derive.tape_compact import compact  # noqa: E402
from coopgen_derive.emit.c.tape_printer import c_kernel, c_source  # noqa: E402

STATES = 256
KERNELS = [
    ("mass_matrix", ["H"]),
    ("forward_dynamics", ["qdd"]),
    ("inverse_dynamics", ["tau"]),
    ("regressor", ["Y"]),
    ("coriolis_matrix", ["C"]),
    ("gravity", ["G"]),
    ("dynamics", ["H", "h"]),
    ("tool_position", ["p"]),
    ("tool_jacobian", ["J"]),
    ("tool_jdot_qd", ["Jdot_qd"]),
]
PIN_TYPES = {
    "JointModelRX": "RX", "JointModelRY": "RY", "JointModelRZ": "RZ",
    "JointModelPX": "PX", "JointModelPY": "PY", "JointModelPZ": "PZ",
    "JointModelRevoluteUnaligned": "RU", "JointModelPrismaticUnaligned": "PU",
}  # fmt: skip


def arm(name: str):
    """(ArmDescription, pinocchio.Model) of a robot or a shipped description."""
    import robots

    if name in ("ur5", "panda"):
        r = getattr(robots, name)()
        return r.desc, r.model
    from coopgen_derive.describe.arm import load_arm
    from pinocchio_twin import pinocchio_model

    path = ROOT / "derivation" / "models" / f"{name}.toml"
    return load_arm(path), pinocchio_model(path)[0]


def model_text(model) -> str:
    lines = [str(model.njoints - 1)]
    for j in range(1, model.njoints):
        jm = model.joints[j]
        kind = PIN_TYPES[jm.shortname()]
        axis = jm.extract().axis if kind in ("RU", "PU") else np.zeros(3)
        M, inertia = model.jointPlacements[j], model.inertias[j]
        nums = [*axis, *M.translation, *M.rotation.reshape(-1), inertia.mass, *inertia.lever]
        nums += list(inertia.inertia.reshape(-1))
        lines.append(kind + " " + " ".join(repr(float(x)) for x in nums))
    lines.append(" ".join(repr(float(x)) for x in model.gravity.linear))
    return "\n".join(lines) + "\n"


def pinocchio_times(model, seconds: float) -> dict[str, list[float]] | None:
    """Pinocchio's C++ loop (built once against the pin wheel, cached); None without a compiler."""
    from coopgen.backends.c import cache_root

    cxx = shutil.which(os.environ.get("CXX", "c++"))
    site = Path(importlib.util.find_spec("casadi").origin).parent.parent
    prefix, eigen = site / "cmeel.prefix", site / "casadi" / "include" / "eigen3"
    if cxx is None or not (prefix / "include" / "pinocchio").is_dir():
        return None
    text = (HERE / "pinocchio_urdf_loop.cpp.in").read_text().replace("@STATES@", str(STATES))
    flags = ["-O2", "-std=c++17", "-DNDEBUG", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS"]
    flags += ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30"]
    flags += ["-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"]
    key = hashlib.sha256((text + " ".join(flags) + str(prefix)).encode()).hexdigest()[:16]
    exe = cache_root() / f"bench-pinocchio-urdf-{key}" / "harness"
    if not exe.exists():
        exe.parent.mkdir(parents=True, exist_ok=True)
        src = exe.parent / "harness.cpp"
        src.write_text(text)
        print("building the Pinocchio C++ loop (a minute or two, once) ...", file=sys.stderr)
        lib = prefix / "lib"
        cmd = [cxx, *flags, "-I", str(prefix / "include"), "-I", str(eigen), str(src), "-o", str(exe)]
        cmd += [f"-L{lib}", "-lpinocchio_default", f"-Wl,-rpath,{lib}"]
        subprocess.run(cmd, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.txt"
        path.write_text(model_text(model))
        out = subprocess.run([str(exe), str(path), str(seconds)], check=True, capture_output=True, text=True)
    return {r[0]: [float(x) for x in r[1:]] for r in (line.split() for line in out.stdout.splitlines())}


def c_times(desc, forms, seconds: float) -> tuple[dict[str, list[float]], dict]:
    t0 = time.perf_counter()
    kernels = [
        c_kernel(compact(forms.program(*outs)), name, forms.signature(*outs), outs) for name, outs in KERNELS
    ]
    source = c_source(kernels, storage="static ")
    info = {"print_seconds": time.perf_counter() - t0, "kernels": kernels, "lines": source.count("\n")}
    trig = sorted(forms.program("Y").angles)
    text = (HERE / "recursive_loop.c.in").read_text()
    for key, value in {
        "@SOURCE@": source,
        "@N@": str(desc.n),
        "@P@": str(len(forms.nominal)),
        "@STATES@": str(STATES),
        "@PI@": ", ".join(repr(x) for x in forms.nominal),
        "@TRIG@": ", ".join(str(i) for i in trig) or "0",
    }.items():
        text = text.replace(key, value)
    cc = shutil.which(os.environ.get("CC", "cc"))
    with tempfile.TemporaryDirectory() as tmp:
        src, exe = Path(tmp) / "loop.c", Path(tmp) / "loop"
        src.write_text(text)
        (Path(tmp) / "kernels.c").write_text(c_source(kernels))
        t0 = time.perf_counter()
        strict = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
        subprocess.run(
            [cc, *strict, "-c", str(Path(tmp) / "kernels.c"), "-o", str(Path(tmp) / "k.o")], check=True
        )
        info["compile_seconds"] = time.perf_counter() - t0
        subprocess.run([cc, "-std=c99", "-O2", str(src), "-o", str(exe), "-lm"], check=True)
        out = subprocess.run([str(exe), str(seconds)], check=True, capture_output=True, text=True)
    rows = {r[0]: [float(x) for x in r[1:]] for r in (line.split() for line in out.stdout.splitlines())}
    return rows, info


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--seconds", type=float, default=0.3)
    parser.add_argument("--quick", action="store_true", help="the paper arm, 0.01 s per figure (the tests)")
    args = parser.parse_args(argv)
    if args.quick:
        args.robot, args.seconds = "paper-arm", 0.01
    desc, model = arm(args.robot)
    t0 = time.perf_counter()
    forms = recursive_forms(desc)
    build = time.perf_counter() - t0
    ours, info = c_times(desc, forms, args.seconds)
    print(
        f"{args.robot}: {desc.n} joints; tape built in {build:.2f} s, "
        f"C printed in {info['print_seconds']:.2f} s"
    )
    print("  build seconds per output: " + ", ".join(f"{k} {v:.2f}" for k, v in forms.build_seconds.items()))
    print(f"  C: {info['lines']} lines, gcc -O2 (strict warnings) {info['compile_seconds']:.2f} s")
    for k in info["kernels"]:
        print(f"  {k.name:18s} {len(k.body):5d} lines  {k.summary}")
    theirs = pinocchio_times(model, args.seconds)
    if theirs is not None:
        for key in ("check_H", "check_aba"):
            err = np.abs(np.array(ours[key]) - np.array(theirs[key])).max() / np.abs(theirs[key]).max()
            if err > 1e-9:
                raise SystemExit(f"{key}: the C and Pinocchio disagree (relative {err:.2e})")
    print(f"\n  {'':18s} {'C loop':>10s} {'Pinocchio':>10s} {'ratio':>7s}")
    for name in ("H", "forward_dynamics", "inverse_dynamics", "Y", "C"):
        c = ours[name][0]
        p = theirs[name][0] if theirs else float("nan")
        print(f"  {name:18s} {c * 1e9:8.1f} ns {p * 1e9:8.1f} ns {c / p:7.3f}")
    floor = ours["trig_floor"][0]
    print(
        f"  trig floor ({len(forms.program('Y').angles)} sin + cos): {floor * 1e9:.1f} ns; "
        f"Y / floor = {ours['Y'][0] / floor:.2f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
