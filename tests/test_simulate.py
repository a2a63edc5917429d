"""Closed-loop runs: the Lyapunov claims of both laws, the sign of each law, convergence in dt, the
printed regressor's bias, divergence handling, sampled control and the disturbances.

Cost: the paper's four 3 s runs at dt = 1e-4 are shared by the tests (one module fixture); the
dt-halving test adds the same four at dt = 5e-5. The engine-agreement test uses 0.05 s at
dt = 1e-3 (the plain Python loop is slow), which is enough: it compares the two evaluations of
the same step, not long-time behaviour. The 6 s convergence runs use dt = 2e-4, where RK4 still
holds the energy identity to 1e-6 of V(0).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from coopgen import available_models, load_model
from coopgen.cli import main
from coopgen.control import robust_ultimate_bound
from coopgen.paper.reproduce import printed_bias, run_cases, summarise
from coopgen.paper.scenario import CONTROLLERS, GAINS, paper_controller, paper_path
from coopgen.sim import Disturbances, SimulationDiverged, casadi_engine, reference_times, simulate
from coopgen.tasks import joint_reference

SYSTEM = "paper" if "paper" in available_models() else "paper-arm"
DT = 1e-4


@pytest.fixture(scope="module")
def model():
    return load_model(SYSTEM)


@pytest.fixture(scope="module")
def cases(model):
    """The paper's four runs, (line, semicircle) x (adaptive, robust), 3 s at dt = 1e-4."""
    return run_cases(model, dt=DT)


@pytest.fixture(scope="module")
def line_ref(model):
    return joint_reference(model, paper_path("line"), reference_times(3.0, DT)[1])


def _W(log, ctrl):
    """-dV/dt of the ideal adaptive loop: e'^T K_D e' + e^T Lambda K_D Lambda e."""
    lam, kd = np.asarray(ctrl.lam), np.asarray(ctrl.kd)
    return np.sum(kd * (log.ed**2 + lam**2 * log.e**2), axis=1)


def _integral(y, dt):
    return np.concatenate([[0.0], np.cumsum((y[1:] + y[:-1]) / 2 * dt)])


# --- the two engines -------------------------------------------------------------------------
@pytest.mark.parametrize(
    "label, make, kwargs",
    [
        ("adaptive + projection", lambda m: paper_controller(m, "adaptive", "line"), {}),
        ("adaptive", lambda m: paper_controller(m, "adaptive", "semicircle", projection=False), {}),
        ("robust Eq. 30", lambda m: paper_controller(m, "robust", "line"), {}),
        ("robust Eq. 27", lambda m: paper_controller(m, "robust", "line", norm_bound=True), {}),
        ("computed torque", lambda m: paper_controller(m, "computed_torque", "line"), {}),
        (
            "sampled + friction + disturbance",
            lambda m: paper_controller(m, "adaptive", "line"),
            {
                "control_rate": 500.0,
                "disturbances": Disturbances(
                    friction_percent=3.0, torque=lambda t: np.outer(np.sin(7 * t), [0.3, -0.5, 0.2])
                ),
            },
        ),
    ],
)
def test_composed_step_equals_plain_python_loop(model, monkeypatch, label, make, kwargs):
    ctrl = make(model)
    path = paper_path("semicircle")
    monkeypatch.setattr(casadi_engine, "CHUNK", 7)  # several chunks, the last one padded
    fast = simulate(model, path, ctrl, duration=0.05, dt=1e-3, **kwargs)
    slow = simulate(model, path, ctrl, duration=0.05, dt=1e-3, engine="python", **kwargs)
    assert len(fast.t) == len(slow.t) == 51
    assert fast.signals.keys() == slow.signals.keys()
    for name in ("q", "qd", "tau", "V", *fast.signals):
        a, b = getattr(fast, name), getattr(slow, name)
        assert np.allclose(a, b, rtol=1e-11, atol=1e-12), (label, name, np.abs(a - b).max())
    assert np.abs(fast.e).max() > 1e-6  # the loop is doing something


# --- adaptive: Lyapunov and convergence ------------------------------------------------------
@pytest.mark.parametrize("path", ["line", "semicircle"])
def test_adaptive_lyapunov_never_increases(model, cases, path):
    """The paper's scenario (pi_hat(0) = table3, box [table2, table3])."""
    log = cases[path]["adaptive"]
    ctrl = paper_controller(model, "adaptive", path)
    V = log.V
    assert V[0] > 0.1  # pi_hat(0) = table3 is far from the truth
    # V' = -W <= 0 (Eq. 22); with the projection V' <= -W. RK4's error is far below 1e-9 V(0).
    assert np.diff(V).max() <= 1e-9 * V[0]
    assert np.max(V - V[0] + _integral(_W(log, ctrl), DT)) <= 1e-6 * V[0]


@pytest.mark.parametrize("path", ["line", "semicircle"])
def test_adaptive_law_alone_satisfies_eq_22_and_the_error_decays(model, path):
    """Eqs. 11-21 without the box, 6 s (the motion ends at 2 s), dt = 2e-4: V(t) - V(0) = -int W
    (Eq. 22), and every joint's error over the last second is below its value at 1 s.

    Not on the paper's 3 s runs with the box: there the true pi sits on the box's lower corner
    (table2), the estimates of pi6..pi8 stop on it and the excess of pi12 (1.1 vs 0.5, which
    shares their gravity columns) drains only through K_pi,12 = 8, so on "paper" the errors of
    joints 2 and 3 over 2..3 s exceed their values at 1 s; results.md reports that as measured."""
    dt, duration = 2e-4, 6.0
    ctrl = paper_controller(model, "adaptive", path, projection=False)
    log = simulate(model, paper_path(path), ctrl, duration=duration, dt=dt)
    gap = log.V - log.V[0] + _integral(_W(log, ctrl), dt)
    assert np.abs(gap).max() < 1e-6 * log.V[0]
    assert np.diff(log.V).max() <= 1e-9 * log.V[0]
    at_1s = np.abs(log.e[np.searchsorted(log.t, 1.0)])
    last = np.abs(log.e[log.t >= duration - 1.0]).max(axis=0)
    assert np.all(last < at_1s), (last, at_1s)


def test_flipping_the_adaptation_law_breaks_it(model, cases, line_ref):
    good = cases["line"]["adaptive"]
    ctrl = dataclasses.replace(paper_controller(model, "adaptive", "line"), sign=-1.0)
    bad = simulate(model, line_ref, ctrl, dt=DT)
    assert np.diff(bad.V).max() > 1e-6 * bad.V[0]  # the Lyapunov test above fails for it
    assert np.all(np.array(bad.metrics()["rms_error_deg"]) > np.array(good.metrics()["rms_error_deg"]))


# --- robust: the ultimate bound and the saturation -------------------------------------------
def _robust_bound(model, log, ctrl):
    h_max = max(np.linalg.eigvalsh(model.H(q, model.param_sets["table2"])).max() for q in log.q[::50])
    eps = np.full(model.n_params, 1.0)
    return robust_ultimate_bound(ctrl.lam, ctrl.kd, model.param_sets["table4"], eps, h_max, V0=log.V[0])


@pytest.mark.parametrize("path", ["line", "semicircle"])
def test_robust_error_stays_inside_the_lyapunov_bound(model, cases, path):
    log = cases[path]["robust"]
    ctrl = paper_controller(model, "robust", path)
    # The argument needs |pi0 - pi| <= rho componentwise: table3 - table2 <= table4.
    delta = np.abs(model.param_sets["table3"] - model.param_sets["table2"])
    assert np.all(delta <= model.param_sets["table4"] + 1e-12)
    bound = _robust_bound(model, log, ctrl)
    assert log.V.max() <= bound["V"] * (1 + 1e-9)
    assert np.all(np.abs(log.e).max(axis=0) <= bound["e"])
    # The flipped robust term pushes the error out of the same bound.
    flipped = dataclasses.replace(ctrl, sign=-1.0)
    bad = simulate(
        model, joint_reference(model, paper_path(path), reference_times(3.0, DT)[1]), flipped, dt=DT
    )
    assert bad.V.max() > bound["V"] or np.any(np.abs(bad.e).max(axis=0) > bound["e"])
    assert np.all(np.array(bad.metrics()["rms_error_deg"]) > np.array(log.metrics()["rms_error_deg"]))


def test_robust_u_saturates_exactly_where_w_leaves_the_boundary_layer(model, cases):
    rho, eps = model.param_sets["table4"], 1.0
    saturated = inside = 0
    for path in ("line", "semicircle"):
        log = cases[path]["robust"]
        w, u = log.w, log.u
        out = np.abs(w) > eps
        assert np.allclose(u[out], (np.sign(w) * rho)[out], rtol=0, atol=1e-14)
        assert np.all(np.abs(u[~out]) <= np.broadcast_to(rho, u.shape)[~out] + 1e-15)
        assert np.allclose(u[~out], (rho * w / eps)[~out], rtol=1e-12, atol=1e-15)
        saturated += int(out.sum())
        inside += int((~out & (np.abs(w) > 1e-6)).sum())
    assert saturated > 0 and inside > 0  # both regimes occur along the paper's runs


# --- convergence in dt -----------------------------------------------------------------------
def _same_third_digit(a: float, b: float) -> bool:
    """|a - b| below half a unit of the third significant digit of a."""
    if a == b:
        return True
    return abs(a - b) < 0.5 * 10 ** (np.floor(np.log10(abs(a))) - 2)


def test_halving_dt_changes_no_reported_figure_in_its_third_digit(model, cases):
    coarse = summarise(cases)
    fine = summarise(run_cases(model, dt=DT / 2))
    checked = 0
    for path, by_ctrl in coarse.items():
        for kind, figures in by_ctrl.items():
            for key, values in figures.items():
                for j, (a, b) in enumerate(zip(np.atleast_1d(values), np.atleast_1d(fine[path][kind][key]))):
                    assert _same_third_digit(a, b), (path, kind, key, j, a, b)
                    checked += 1
    assert checked == 2 * len(CONTROLLERS) * (4 * 3 + 1)


# --- the printed appendix regressor ----------------------------------------------------------
def test_printed_regressor_leaves_a_steady_bias_on_joint_1(model, cases):
    printed = model.folder / "printed_Y.casadi"
    if not printed.exists():
        pytest.skip(f"{model.name} has no printed_Y.casadi")
    bias = printed_bias(model, dt=DT, derived=cases["line"])
    for row in bias.values():
        mean = row["joint1_mean_error_deg"]
        # Steady: nearly constant over the last second, far from the derived model's error, and what
        # the printed y(1,12) = g predicts: e_1 = -g pi_12 / (K_D1 Lambda_1).
        assert abs(mean) > 20 * abs(row["derived_joint1_mean_error_deg"])
        assert row["joint1_error_spread_deg"] < 0.05 * abs(mean)
        assert mean == pytest.approx(row["predicted_joint1_bias_deg"], rel=0.05)
    g = GAINS["line"]["adaptive"]
    expected = -np.degrees(model.gravity * model.param_sets["table2"][-1] / (g["kd"][0] * g["lam"][0]))
    assert bias["adaptive"]["pi12_effective"] == pytest.approx(model.param_sets["table2"][-1])
    assert bias["adaptive"]["joint1_mean_error_deg"] == pytest.approx(expected, rel=0.05)
    f = ca.Function.load(str(printed))
    assert f.size_out(0) == (3, 12)


# --- divergence ------------------------------------------------------------------------------
def test_a_diverging_run_stops_with_the_time_and_keeps_the_log(model, line_ref):
    ctrl = dataclasses.replace(paper_controller(model, "adaptive", "line"), kd=[-15.0, -30.0, -10.0])
    with pytest.raises(
        SimulationDiverged, match=r"stopped at t = \d\.\d{4} s: \|e_\d\| = .* exceeds"
    ) as info:
        simulate(model, line_ref, ctrl, dt=DT, error_bound=0.5)
    err = info.value
    log = err.log
    assert 0 < len(log.t) < 30001 and err.t == pytest.approx(log.t[-1] + DT)
    assert np.all(np.isfinite(log.q)) and np.abs(log.e).max() <= 0.5
    assert log.message == str(err) and len(log.tau) == len(log.V) == len(log.t)
    # The plain loop stops at the same step.
    with pytest.raises(SimulationDiverged) as slow:
        simulate(model, paper_path("line"), ctrl, duration=err.t + 0.01, dt=DT, engine="python")
    assert slow.value.t == pytest.approx(err.t)
    with pytest.raises(SimulationDiverged, match="non-finite"):
        simulate(model, line_ref, ctrl, dt=DT, error_bound=np.inf)


def test_cli_writes_the_partial_log_of_a_diverging_run(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["simulate", "--system", SYSTEM, "--controller", "adaptive", "--path", "line",
                 "--kd=-15,-30,-10", "--out", str(out)])  # fmt: skip
    assert code == 2
    assert "stopped at t = " in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and "stopped at t" in summary["message"]
    data = np.load(out / "log.npz")
    assert 0 < len(data["t"]) < 30001 and data["t"][-1] == pytest.approx(summary["t_end"])


# --- sampled control and disturbances ----------------------------------------------------------
def test_sampled_control_holds_the_torque_between_samples(model, cases, line_ref):
    log = simulate(model, line_ref, paper_controller(model, "adaptive", "line"), dt=DT, control_rate=1000.0)
    hold = 10
    held = (np.arange(len(log.t)) // hold) * hold  # the last sample instant at or before each step
    assert np.array_equal(log.tau, log.tau[held])
    samples = log.tau[:-1:hold]  # the final row repeats the last held torque
    assert np.all(np.any(samples[1:] != samples[:-1], axis=1))  # a new value at each sample
    cont = cases["line"]["adaptive"].metrics()["max_abs_error_deg"]
    got = log.metrics()["max_abs_error_deg"]
    assert np.allclose(got, cont, rtol=0.1)  # 1 kHz is fast for these gains: close to continuous
    assert got != cont
    with pytest.raises(ValueError, match="control_rate"):
        simulate(model, line_ref, paper_controller(model, "adaptive", "line"), dt=DT, control_rate=3000.0)


def test_friction_and_a_torque_disturbance_are_felt_and_rejected(model, cases, line_ref):
    ctrl = paper_controller(model, "robust", "line")
    dist = Disturbances(
        friction_percent=3.0, torque=lambda t: np.outer(np.sin(2 * np.pi * t), [0.2, 0.5, 0.1])
    )
    log = simulate(model, line_ref, ctrl, dt=DT, disturbances=dist)
    base = cases["line"]["robust"]
    diff = np.abs(log.e - base.e).max(axis=0)
    assert np.all(diff > 1e-6)  # both act on every joint
    assert np.abs(log.e).max() < 2 * np.abs(base.e).max()  # and the loop still tracks


def test_payload_adds_its_weight_to_the_static_torque(model, line_ref):
    if model.kind != "cooperative":
        with pytest.raises(ValueError, match="payload_mass"):
            simulate(model, line_ref, paper_controller(model, "robust", "line"),
                     disturbances=Disturbances(payload_mass=0.3))  # fmt: skip
        return
    ctrl = paper_controller(model, "adaptive", "line")
    base = simulate(model, line_ref, ctrl, dt=DT)
    heavy = simulate(model, line_ref, ctrl, dt=DT, disturbances=Disturbances(payload_mass=0.3))
    # At rest at the end the torque holds the plant's weight, G(q) with the payload: the extra
    # 0.3 kg at the object's centre needs J^T (0, 0, 0.3 g) more, J the tool Jacobian (the object
    # translates with the tool).
    for log, mass in ((base, 0.0), (heavy, 0.3)):
        q = log.q[-1]
        weight = model.G(q, model.param_sets["table2"]) + model.tool_point_jacobian(q).T @ [
            0.0,
            0.0,
            mass * model.gravity,
        ]
        assert np.allclose(log.tau[-1], weight, atol=1e-3 * np.abs(weight).max())
    assert not np.allclose(heavy.tau[-1], base.tau[-1], atol=1e-2)


def test_everything_but_the_figures_runs_without_matplotlib():
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "import coopgen.sim, coopgen.tasks, coopgen.control\n"
        "import coopgen.paper.reproduce, coopgen.cli\n"
        "from coopgen import plots\n"
        "try:\n"
        "    plots.error_figure({}, 0, 't', 'x.png')\n"
        "except RuntimeError as exc:\n"
        "    print(exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "plots need matplotlib" in out


def test_per_arm_torques_are_the_models_split(model, cases):
    log = cases["line"]["adaptive"]
    if not getattr(model, "is_cooperative", False):
        assert log.tau_arms is None
        return
    assert log.tau_arms.shape == (len(log.t), sum(model.info.arm_sizes))
    for k in range(0, len(log.t), 3001):
        assert np.allclose(log.tau_arms[k], np.concatenate(model.distribute(log.q[k], log.qd[k], log.tau[k])))
    if model.name == "paper":  # both arms move alike: equal sharing
        assert np.allclose(log.tau_arms[:, :3], log.tau / 2) and np.allclose(log.tau_arms[:, 3:], log.tau / 2)


def test_reproduce_writes_figures_json_and_markdown(tmp_path, model):
    """End to end at a coarse dt = 5e-4 (this checks the outputs, not the figures' accuracy)."""
    from coopgen.paper.reproduce import reproduce

    results = reproduce(tmp_path, system=model.name, dt=5e-4, progress=False)
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["line"]["adaptive"] == results["line"]["adaptive"]
    for path in ("line", "semicircle"):
        for kind in ("adaptive", "robust"):
            figures = written[path][kind]
            for key in ("max_abs_error_deg", "rms_error_deg", "final_abs_error_deg", "max_abs_torque"):
                assert len(figures[key]) == 3 and all(x >= 0 for x in figures[key])
            assert figures["rms_error_deg"] <= figures["max_abs_error_deg"]
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) == 22 and {f"fig{k}" for k in range(2, 8)} <= {p.split("_")[0] for p in pngs}
    # per case: the joints against the reference and the torque
    assert {f"{f}_{path}_{kind}.png" for f in ("joints", "torque") for path in ("line", "semicircle")
            for kind in ("adaptive", "robust", "computed_torque")} <= set(pngs)  # fmt: skip
    md = (tmp_path / "results.md").read_text()
    # The RMS claim of each path, decided again here from the figures.
    for path in ("line", "semicircle"):
        a, r = written[path]["adaptive"]["rms_error_deg"], written[path]["robust"]["rms_error_deg"]
        holds = all(x < y for x, y in zip(a, r))
        row = next(line for line in md.splitlines() if line.startswith(f"| {path}: adaptive tracks better"))
        assert row.split(" | ")[1] == ("yes" if holds else "**no**")
    assert ("printed appendix regressor" in md) and (written["printed_regressor"] is not None) == (
        model.backend.has("printed_Y")
    )


def test_progress_bar_appears_only_on_long_runs():
    import io

    from coopgen.sim import ProgressBar

    quiet = io.StringIO()
    bar = ProgressBar("short", after=60.0, stream=quiet)
    for k in range(1, 11):
        bar(k / 10)
    assert quiet.getvalue() == ""
    shown = io.StringIO()
    bar = ProgressBar("long", after=0.0, stream=shown)
    for k in range(1, 11):
        bar(k / 10)
    lines = shown.getvalue().splitlines()
    assert lines[-1].startswith("long [") and "100%" in lines[-1] and 2 <= len(lines) <= 5
