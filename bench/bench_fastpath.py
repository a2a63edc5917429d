"""The fast path, measured against what users run otherwise:

1. a whole run of the paper's line case on the paper arm (adaptive law, 3 s at dt = 1e-4) in the
   generated C, against MuJoCo (mj_step, RK4) stepped from Python with the same law in numpy;
2. one Model.Y call on the C backend from Python against pinocchio.computeJointTorqueRegressor
   from Python (and H, forward dynamics against crba, aba);
3. a stack of N = 1000 states in one call against a Python loop of single calls;
4. sweep runs per second per core (the paper case), and the 1000-run sweep that implies on 2 cores;
5. ``coopgen reproduce --no-plots``, wall clock.

    .venv/bin/python bench/bench_fastpath.py [--quick] [--json FILE]

Before anything is timed, the two engines of each pair are checked to do the same work (the
MuJoCo arm's mass matrix and bias forces are the model's; both loops track the path; Pinocchio's
regressor reproduces the model's torques; the stack equals the loop). ``--quick`` runs every part
on small sizes (a check that the benchmark still runs, not a measurement). Goals are reported,
never asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(ROOT), str(HERE), str(ROOT / "tests")]

import coopgen  # noqa: E402
from coopgen.control import adaptive_law, tracking_errors  # noqa: E402
from coopgen.paper.scenario import paper_controller, paper_path  # noqa: E402
from coopgen.sim import reference_times, simulate  # noqa: E402
from coopgen.tasks import joint_reference  # noqa: E402

ARM = "paper-arm"
DT = 1e-4


def best_of(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def per_call(fn, states: int, seconds: float) -> float:
    """Best of 5 repeats of the mean time per call, fn(i) cycling over the states."""
    calls = 16
    while True:
        t0 = time.perf_counter()
        for i in range(calls):
            fn(i % states)
        if time.perf_counter() - t0 > seconds / 5:
            break
        calls *= 2
    return min(best_of(lambda: [fn(i % states) for i in range(calls)], 1) / calls for _ in range(5))


def mujoco_loop(arm: coopgen.Model, ref, ctrl, steps: int) -> tuple[float, np.ndarray]:
    """The MuJoCo-stepped run: each step, the adaptive law in numpy (Y from Model.Y on the C
    backend), its torque held over the step, pi_hat advanced by explicit Euler in the box."""
    import mujoco
    from mujoco_arm import arm_mjcf

    from coopgen.plants import MujocoPlant

    model = mujoco.MjModel.from_xml_string(arm_mjcf(ROOT / "derivation" / "models" / f"{ARM}.toml", DT))
    plant = MujocoPlant(model)
    data, q, qd = plant.data, np.array([0.3, 0.5, -0.7]), np.array([0.1, -0.2, 0.3])
    data.qpos[:], data.qvel[:] = q, qd
    mujoco.mj_forward(model, data)
    M = np.zeros((arm.n, arm.n))
    mujoco.mj_fullM(model, data, M)
    pi = arm.param_sets["nominal"]
    if not (
        np.allclose(M, arm.H(q, pi), atol=1e-9)
        and np.allclose(data.qfrc_bias, arm.C(q, qd, pi) @ qd + arm.G(q, pi))
    ):
        raise SystemExit("the MuJoCo arm is not the model's arm")
    c = ctrl.bind(arm)
    state = {"pi_hat": c.pi_hat0.copy()}
    Q, QD, QDD = ref.q[::2], ref.qd[::2], ref.qdd[::2]

    def law(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        k = min(int(round(t / DT)), len(Q) - 1)
        _, _, v0, a0, sigma = tracking_errors(q, qd, Q[k], QD[k], QDD[k], c.lam)
        tau, rate = adaptive_law(arm.Y(q, qd, v0, a0), sigma, state["pi_hat"], c.kd, c.kpi, c.pi_lo, c.pi_hi)
        state["pi_hat"] = np.clip(state["pi_hat"] + DT * rate, c.pi_lo, c.pi_hi)
        return tau

    plant.set_state(ref.q[0], np.zeros(arm.n))
    t0 = time.perf_counter()
    log = plant.run(law, steps)
    return time.perf_counter() - t0, log.q


def whole_run(quick: bool) -> dict:
    arm = coopgen.load_model(ARM, backend="c")
    duration = 0.3 if quick else 3.0
    steps, grid = reference_times(duration, DT)
    ref = joint_reference(arm, paper_path("line"), grid)
    ctrl = paper_controller(arm, "adaptive", "line")
    c_log = simulate(arm, ref, ctrl, plant="nominal", duration=duration, dt=DT)
    c_time = best_of(
        lambda: simulate(arm, ref, ctrl, plant="nominal", duration=duration, dt=DT), 3 if quick else 7
    )
    # the same work as the MuJoCo loop: the law once per step, held over the four RK4 stages
    run = {"plant": "nominal", "duration": duration, "dt": DT, "control_rate": 1.0 / DT}
    held_log = simulate(arm, ref, ctrl, **run)
    held_time = best_of(lambda: simulate(arm, ref, ctrl, **run), 3 if quick else 7)
    mj_time, mj_q = mujoco_loop(arm, ref, ctrl, steps)
    e_c, e_mj = np.abs(c_log.e).max(), np.abs(ref.q[::2] - mj_q).max()
    if not (e_mj < 2 * e_c + 1e-4 and e_c < 2 * e_mj + 1e-4):
        raise SystemExit(f"the two loops do not track alike: max |e| {e_c:.3g} (C), {e_mj:.3g} (MuJoCo) rad")
    # the same loop with the law's Y from the CasADi backend (what the default backend's call costs)
    casadi_time = mujoco_loop(coopgen.load_model(ARM), ref, ctrl, steps)[0]
    return {
        "duration_s": duration, "c_s": c_time, "mujoco_s": mj_time, "ratio": c_time / mj_time,
        "mujoco_casadi_y_s": casadi_time, "ratio_casadi_y": c_time / casadi_time,
        "max_error_c_rad": float(e_c), "max_error_mujoco_rad": float(e_mj),
        "max_q_difference_rad": float(np.abs(c_log.q - mj_q).max()),
        "c_held_s": held_time, "ratio_held": held_time / mj_time,
        "max_q_difference_held_rad": float(np.abs(held_log.q - mj_q).max()),
    }  # fmt: skip


def calls(quick: bool) -> dict:
    import pinocchio as pin
    from pinocchio_twin import pinocchio_model

    arm = coopgen.load_model(ARM, backend="c")
    pm, pd = pinocchio_model(ROOT / "derivation" / "models" / f"{ARM}.toml")
    rng = np.random.default_rng(1)
    q, qd, v, a, tau = (rng.uniform(-2, 2, (256, arm.n)) for _ in range(5))
    pi = arm.param_sets["nominal"]
    standard = np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])
    Yp = pin.computeJointTorqueRegressor(pm, pd, q[3], qd[3], a[3]) @ standard
    if not np.allclose(Yp, arm.inverse_dynamics(q[3], qd[3], a[3]), atol=1e-9):
        raise SystemExit("Pinocchio's regressor does not reproduce the model's torques")
    seconds = 0.02 if quick else 0.3
    regressor = pin.computeJointTorqueRegressor
    pairs = {
        "Y": (lambda i: arm.Y(q[i], qd[i], v[i], a[i]), lambda i: regressor(pm, pd, q[i], qd[i], a[i])),
        "H": (lambda i: arm.H(q[i], pi), lambda i: pin.crba(pm, pd, q[i])),
        "forward_dynamics": (
            lambda i: arm.forward_dynamics(q[i], qd[i], tau[i], pi),
            lambda i: pin.aba(pm, pd, q[i], qd[i], tau[i]),
        ),
    }
    out = {}
    for name, (ours, theirs) in pairs.items():
        t_ours, t_pin = per_call(ours, 256, seconds), per_call(theirs, 256, seconds)
        out[name] = {"coopgen_c_us": t_ours * 1e6, "pinocchio_us": t_pin * 1e6, "ratio": t_ours / t_pin}
    return out


def stacked(quick: bool) -> dict:
    out = {}
    rows = 1000
    for system in (ARM, "paper"):
        for backend in ("c", "casadi"):
            m = coopgen.load_model(system, backend=backend)
            rng = np.random.default_rng(2)
            Q = m.q_nominal + rng.uniform(-0.05, 0.05, (rows, m.n))
            QD, V, A = (rng.uniform(-1, 1, (rows, m.n)) for _ in range(3))
            looped = np.array([m.Y(Q[i], QD[i], V[i], A[i]) for i in range(rows)])
            if not np.array_equal(m.Y(Q, QD, V, A), looped):
                raise SystemExit(f"{system} {backend}: the stack differs from the loop")
            repeats = 2 if quick else 5
            t_stack = best_of(lambda m=m, Q=Q, QD=QD, V=V, A=A: m.Y(Q, QD, V, A), repeats) / rows
            t_loop = (
                best_of(lambda m=m, Q=Q, QD=QD, V=V, A=A: [m.Y(*r) for r in zip(Q, QD, V, A)], repeats) / rows
            )
            out[f"{system} {backend}"] = {
                "stacked_us": t_stack * 1e6,
                "looped_us": t_loop * 1e6,
                "ratio": t_loop / t_stack,
            }
    return out


def sweep(quick: bool) -> dict:
    from coopgen.sweep import SweepSpec, run_sweep
    from coopgen.sweep.executors import cores

    samples = 8 if quick else 1000
    spec = SweepSpec(system="paper", backend="c", controllers=("adaptive",), duration=0.3 if quick else 3.0)
    with tempfile.TemporaryDirectory() as tmp:
        summary = run_sweep(spec, Path(tmp), samples, 0, "table2", progress=False, plot=False)
    per_core = summary["runs_per_second_per_core"]
    return {
        "runs": summary["runs"], "workers": summary["workers"], "cores": cores(),
        "seconds": summary["seconds"], "runs_per_second_per_core": per_core, "duration_s": spec.duration,
        "seconds_for_1000_on_2_cores": 1000 / (2 * per_core) * (3.0 / spec.duration),
    }  # fmt: skip


def reproduce(quick: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "coopgen", "reproduce", "--no-plots", "--out", tmp]
        cmd += ["--dt", "1e-3"] if quick else []
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        subprocess.run(
            cmd, check=True, capture_output=True, env=env, cwd=ROOT
        )  # compiles what it needs, once
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=ROOT)
        return {"seconds": time.perf_counter() - t0, "dt": 1e-3 if quick else DT}


GOALS = [
    ("whole run in C / MuJoCo-stepped loop, Y on the C backend", lambda r: r["whole_run"]["ratio"], 0.01),
    ("the same, Y on the CasADi backend", lambda r: r["whole_run"]["ratio_casadi_y"], 0.01),
    (
        "whole run in C, the law once per step as in the MuJoCo loop / that loop (Y on C)",
        lambda r: r["whole_run"]["ratio_held"],
        0.01,
    ),
    (
        "Model.Y (C, from Python) / Pinocchio's regressor (from Python)",
        lambda r: r["calls"]["Y"]["ratio"],
        1.0,
    ),
    (
        "1000-run sweep of the paper case on 2 cores, s",
        lambda r: r["sweep"]["seconds_for_1000_on_2_cores"],
        30.0,
    ),
    ("coopgen reproduce --no-plots, s", lambda r: r["reproduce"]["seconds"], 2.0),
]


def report(r: dict) -> str:
    w, s, rep = r["whole_run"], r["sweep"], r["reproduce"]
    lines = [f"fast path ({platform.machine()}, {s['cores']} cores, Python {platform.python_version()})", ""]
    lines += [
        f"whole run, {ARM} line adaptive, {w['duration_s']:g} s at dt = {DT:g}: C {w['c_s'] * 1e3:.1f} ms; "
        f"MuJoCo-stepped, Y on the C backend {w['mujoco_s']:.2f} s (ratio {w['ratio']:.2g}), Y on the CasADi "
        f"backend {w['mujoco_casadi_y_s']:.2f} s (ratio {w['ratio_casadi_y']:.2g}); max |e| "
        f"{w['max_error_c_rad']:.2g} rad (C), {w['max_error_mujoco_rad']:.2g} rad (MuJoCo)",
        f"  the C with the law once per step, held over the step as in the MuJoCo loop: "
        f"{w['c_held_s'] * 1e3:.1f} ms (ratio {w['ratio_held']:.2g}); max |q - q_MuJoCo| "
        f"{w['max_q_difference_held_rad']:.2g} rad",
        "",
        "| call from Python | coopgen C | Pinocchio | ratio |",
        "|---|---|---|---|",
    ]
    for name, c in r["calls"].items():
        lines.append(
            f"| {name} | {c['coopgen_c_us']:.2f} us | {c['pinocchio_us']:.2f} us | {c['ratio']:.2f} |"
        )
    lines += [
        "",
        "| Y at 1000 states | stacked, per state | looped, per state | loop / stack |",
        "|---|---|---|---|",
    ]
    for name, c in r["stacked"].items():
        lines.append(f"| {name} | {c['stacked_us']:.3f} us | {c['looped_us']:.3f} us | {c['ratio']:.1f} |")
    lines += [
        "",
        f"sweep: {s['runs']} runs of {s['duration_s']:g} s on {s['workers']} workers in "
        f"{s['seconds']:.1f} s: {s['runs_per_second_per_core']:.2f} runs/s per core",
        f"coopgen reproduce --no-plots (dt = {rep['dt']:g}): {rep['seconds']:.2f} s",
        "",
        "goals (reported, not asserted):",
    ]
    for label, value, goal in GOALS:
        v = value(r)
        lines.append(f"  {label}: {v:.3g} (goal <= {goal:g}: {'met' if v <= goal else 'NOT met'})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--quick", action="store_true", help="small sizes: that it runs, not what it measures"
    )
    parser.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = parser.parse_args(argv)
    results = {}
    for name, part in (("whole_run", whole_run), ("calls", calls), ("stacked", stacked), ("sweep", sweep),
                       ("reproduce", reproduce)):  # fmt: skip
        results[name] = part(args.quick)
    results["quick"] = args.quick
    print(report(results))
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
