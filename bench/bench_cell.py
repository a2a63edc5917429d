"""A cell's closed loop, the shipped two-arm scenario (the adaptive law carrying the box along the
lift, the turn and the set-down, 7.5 s at dt = 1e-3), measured three ways in the same run:

1. the cell's whole-run C (``<prefix>_object_simulate_adaptive``, one call), then every arm's
   joints and torques from the log by C calls;
2. the CasADi engine: the same RK4 loop as graphs of the saved Functions (``mapaccum``);
3. MuJoCo as the plant (both arms from their URDFs, the box held by two welds), stepped from
   Python with the law on the C backend: what a user runs without the whole-run C.

    .venv/bin/python bench/bench_cell.py [--cell two-ur5|two-panda] [--quick] [--json FILE]

The cell is derived into build/cells if needed, and its C compiled once (about a minute). Before
anything is timed, the C and CasADi runs are checked to be the same run (1e-9) and MuJoCo's error
trace to lie within 5 % of its peak of theirs. ``--quick`` runs 0.2 s (that it runs, not what it
measures). Ratios are reported, never asserted.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import coopgen  # noqa: E402
from coopgen.objectspace import scenario  # noqa: E402
from coopgen.objectspace.simulate import simulate_cell  # noqa: E402


def timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def measure(cell: str, quick: bool) -> dict:
    from cells import cell_folder

    from coopgen.objectspace.mujoco_loop import run_mujoco

    folder = cell_folder(cell)
    compile_s, c_model = timed(lambda: coopgen.load_model(folder, backend="c"))
    cas_model = coopgen.load_model(folder)
    duration = 0.2 if quick else None
    path = scenario.demo_path(c_model)
    true = scenario.parameters(c_model).true

    def run(model, engine):
        ctrl = scenario.controllers(model)["adaptive"]
        return simulate_cell(model, path, ctrl, true, duration, internal=scenario.INTERNAL, engine=engine)

    c_s, c_log = min((timed(lambda: run(c_model, "c")) for _ in range(1 if quick else 3)), key=lambda r: r[0])
    cas_s, cas_log = timed(lambda: run(cas_model, "casadi"))
    mj_s, (mj_log, _) = timed(
        lambda: run_mujoco(
            c_model,
            path,
            scenario.controllers(c_model)["adaptive"],
            duration,
            internal=scenario.INTERNAL,
            internal_gain=100.0,
        )  # fmt: skip
    )
    same = max(
        float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))
        for a, b in ((c_log.x, cas_log.x), (c_log.F, cas_log.F), (c_log.pi_hat, cas_log.pi_hat))
    )
    if same > 1e-9:
        raise SystemExit(f"the C and CasADi runs differ by {same:.3g} (relative)")
    e_c, e_mj = (np.linalg.norm(log.position_error, axis=1) for log in (c_log, mj_log))
    trace = float(np.abs(e_c - e_mj).max() / e_c.max())
    if trace > 0.05 and not quick:
        raise SystemExit(f"MuJoCo's error trace is {trace:.1%} of its peak from the own plant's")
    t0 = time.perf_counter()
    ctrl = scenario.controllers(c_model)["adaptive"].bind(c_model)
    from coopgen.objectspace.simulate import arm_quantities

    arm_quantities(c_model, c_log, ctrl)
    arms_s = time.perf_counter() - t0
    return {
        "cell": cell, "duration_s": float(c_log.t[-1]), "steps": len(c_log.t) - 1,
        "load_c_s": compile_s, "c_s": c_s, "c_arm_quantities_s": arms_s, "casadi_s": cas_s,
        "mujoco_s": mj_s, "c_over_casadi": c_s / cas_s, "c_over_mujoco": c_s / mj_s,
        "c_casadi_difference": same, "mujoco_error_trace": trace,
    }  # fmt: skip


def report(r: dict) -> str:
    lines = [
        f"cell {r['cell']}: the adaptive law, {r['duration_s']:.1f} s ({r['steps']} steps), "
        f"{platform.processor() or platform.machine()}",
        f"  whole-run C           {r['c_s']:8.2f} s  (of which the arms' joints and torques "
        f"{r['c_arm_quantities_s']:.2f} s; loading the C {r['load_c_s']:.1f} s, cached after the first)",
        f"  CasADi engine         {r['casadi_s']:8.2f} s  C / CasADi {r['c_over_casadi']:.3f}",
        f"  MuJoCo loop (C law)   {r['mujoco_s']:8.2f} s  C / MuJoCo {r['c_over_mujoco']:.3f}",
        f"  C vs CasADi: {r['c_casadi_difference']:.1e} relative; MuJoCo's error trace within "
        f"{r['mujoco_error_trace']:.1%} of its peak",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--cell", choices=("two-ur5", "two-panda"), default="two-ur5")
    parser.add_argument("--quick", action="store_true", help="0.2 s: that it runs, not what it measures")
    parser.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = parser.parse_args(argv)
    results = measure(args.cell, args.quick)
    results["quick"] = args.quick
    print(report(results))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
