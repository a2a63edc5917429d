"""Scenario files: the round trip (load, save, load gives the same run), one-line errors naming
the file, the field and the value for every kind of mistake, --set and the old flags as
overrides, every shipped system's default scenario inside its workspace, and the report a run
writes (npz and CSV with the tool pose, figures, results.md)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from coopgen import available_models, load_model
from coopgen.cli import main
from coopgen.paper.scenario import paper_controller, paper_path
from coopgen.scenario import Scenario, ScenarioError, default_scenario, run_scenario
from coopgen.sim import simulate

SHIPPED = sorted(available_models())


@pytest.fixture(scope="module")
def ur5_default():
    return default_scenario(load_model("ur5"))


def test_round_trip_gives_the_same_scenario_and_the_same_run(tmp_path, ur5_default):
    short = ur5_default.with_values({"duration": 0.3})
    first = short.save(tmp_path / "a.toml")
    loaded = Scenario.load(first)
    assert loaded == short
    again = Scenario.load(loaded.save(tmp_path / "sub" / "b.toml"))
    assert again == short and (tmp_path / "sub" / "b.toml").read_text() == first.read_text()
    a, b = run_scenario(short).log, run_scenario(again).log
    for name in ("q", "qd", "tau", "V", "pi_hat"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_a_relative_system_path_follows_the_file(tmp_path):
    """A scenario next to its system ("system = '.'") still finds it when saved elsewhere."""
    from coopgen.systems import find_system

    folder = find_system("planar-2link")
    sc = Scenario.load(
        default_scenario(load_model("planar-2link")).with_values({"system": "."}).save(tmp_path / "x.toml")
    )
    sc.folder = folder.resolve()
    moved = Scenario.load(sc.save(tmp_path / "deep" / "er" / "s.toml"))
    assert load_model(moved.system_reference()).name == "planar-2link"


BAD = [  # (dotted field, value written into the file, the value as shown, why)
    ("frobnicate", 1, "1", "unknown field"),
    ("dt", -1e-3, "-0.001", "expected a positive number"),
    ("controller", "pid", "'pid'", "expected one of 'adaptive'"),
    ("adaptive.kd", True, "True", "expected a number, a list of numbers"),
    ("path.kind", "spiral", "'spiral'", "expected one of 'line'"),
    ("path.p1", [0.0, 0.0], "[0.0, 0.0]", "expected 3 finite numbers"),
    ("path.planner.gain", -1.0, "-1.0", "expected a number >= 0"),
    ("disturbances.wind", 3, "3", "unknown field"),
    ("plant", 2, "2", "expected a table"),
]


@pytest.mark.parametrize("field, value, shown, why", BAD, ids=[b[0] for b in BAD])
def test_schema_errors_name_the_file_the_field_and_the_value(tmp_path, field, value, shown, why):
    import copy

    from coopgen.scenario.toml_write import dumps

    data = copy.deepcopy(default_scenario(load_model("paper-arm")).data)
    *tables, key = field.split(".")
    node = data
    for part in tables:
        node = node.setdefault(part, {})
    node[key] = value
    path = tmp_path / "s.toml"
    path.write_text(dumps(data))
    with pytest.raises(ScenarioError) as err:
        Scenario.load(path)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: field '{field}' = {shown}: {why}"), message
    missing = {
        k: v for k, v in copy.deepcopy(default_scenario(load_model("paper-arm")).data).items() if k != "dt"
    }
    path.write_text(dumps(missing))
    with pytest.raises(ScenarioError, match=re.escape(f"{path}: field 'dt' is missing (required)")):
        Scenario.load(path)


MODEL_BAD = [
    ({"adaptive.kpi": [-1.0] * 8}, "adaptive.kpi", "K_pi must be positive definite"),
    ({"adaptive.kd": [1.0, 2.0]}, "adaptive.kd", "expected shape (3,)"),
    ({"adaptive.pi_hat0": "table9"}, "adaptive.pi_hat0", "no parameter set 'table9'"),
    ({"adaptive.pi_lo": None}, "adaptive.pi_lo, adaptive.pi_hi", "give both bounds"),
    ({"plant.scale": [1.0, 2.0]}, "plant.scale", "expected one number or 8"),
    ({"path.q_start": [0.0, 0.1]}, "path.q_start", "expected 3 joint values"),
    ({"path.relative": True}, "path.relative", "needs 'path.q_start'"),
    ({"path.rotation": [0.1, 0.0, 0.0]}, "path.rotation", "only with orientation = 'turn'"),
    ({"path.orientation": "turn", "path.rotation": [4.0, 0.0, 0.0]}, "path.rotation", "a turn of 4 rad"),
    ({"robust.eps": -1.0}, "robust.eps", "the boundary layer must be positive"),
    ({"adaptive.kpi": None}, "adaptive.kpi", "is missing"),
]


@pytest.mark.parametrize("values, field, why", MODEL_BAD, ids=[b[1] for b in MODEL_BAD])
def test_values_the_model_refuses_come_back_as_field_errors(values, field, why):
    """The controllers and the paths validate their own fields; the scenario only names them."""
    base = default_scenario(load_model("paper-arm"))
    kind = field.split(".")[0]
    sc = base.with_values({**values, **({"controller": kind} if kind in ("adaptive", "robust") else {})})
    with pytest.raises(ScenarioError) as err:
        run_scenario(sc.with_values({"duration": 0.01, "dt": 1e-3}))
    message = str(err.value)
    assert "\n" not in message and f"field '{field}'" in message and why in message, message


def test_set_assignments_parse_toml_bare_words_and_removals(ur5_default):
    sc = ur5_default.with_values(["controller=robust", "robust.eps=0.5", "path.T=2.5", "adaptive.pi_lo="])
    assert sc.controller == "robust" and sc.get("robust.eps") == 0.5 and sc.get("path.T") == 2.5
    assert sc.get("adaptive.pi_lo") is None
    with pytest.raises(ScenarioError, match=r"field 'robust.epss' = 1: unknown field"):
        ur5_default.with_values(["robust.epss=1"])
    with pytest.raises(ScenarioError, match="expected KEY=VALUE"):
        ur5_default.with_values(["robust.eps"])


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_system_has_a_default_scenario_inside_its_workspace(name):
    model = load_model(name)
    sc = default_scenario(model)
    log = run_scenario(sc.with_values({"duration": 0.2})).log  # planned, limit-checked, run
    assert len(log.t) == round(0.2 / sc.data["dt"]) + 1 and not log.message
    for arm_q in [model.arm_configurations(q) for q in log.q_des[:: max(1, len(log.t) // 5)]]:
        assert all(np.all(np.isfinite(a)) for a in arm_q)


def test_old_flags_still_run_the_papers_case():
    """`--system paper-arm --path semicircle --controller robust` is the paper's robust case."""
    import argparse

    from coopgen.cli.simulate import add_parser, scenario_of  # noqa: F401 - the CLI's own reading

    top = argparse.ArgumentParser()
    add_parser(top.add_subparsers())
    flags = "--system paper-arm --path semicircle --controller robust --duration 0.2 --dt 1e-3 --friction 3"
    args = top.parse_args(["simulate", *flags.split()])
    sc = scenario_of(args)
    log = run_scenario(sc).log
    model = load_model("paper-arm")
    from coopgen.sim import Disturbances

    direct = simulate(model, paper_path("semicircle"), paper_controller(model, "robust", "semicircle"),
                      duration=0.2, dt=1e-3, disturbances=Disturbances(friction_percent=3.0))  # fmt: skip
    np.testing.assert_allclose(log.q, direct.q, rtol=0, atol=1e-13)


def test_cli_runs_a_scenario_and_writes_the_report(tmp_path, capsys, ur5_default):
    path = ur5_default.save(tmp_path / "ur5.toml")
    out = tmp_path / "run"
    code = main(
        [
            "simulate",
            str(path),
            "--set",
            "duration=0.6",
            "--controller",
            "robust",
            "--out",
            str(out),
            "--plot",
        ]
    )
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert list(printed) == ["ur5 line robust"]
    names = {p.name for p in out.iterdir()}
    assert {"log.npz", "log.csv", "summary.json", "results.md", "scenario.toml"} <= names
    figures = {"joints.png", "error.png", "torque.png", "parameters.png", "lyapunov.png", "tool_path.png"}
    assert figures <= names and all((out / f).stat().st_size > 10_000 for f in figures)
    md = (out / "results.md").read_text()
    assert all(f"![{f}]({f})" in md for f in figures)
    data = np.load(out / "log.npz")
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "log.csv", delimiter=",", skiprows=1)
    assert table.shape == (len(data["t"]), len(header))
    for col in ("x", "y", "z", "qw", "qx", "qy", "qz", "x_des", "position_error", "angle_error"):
        assert col in header
    model = load_model("ur5")
    k = len(data["t"]) // 2
    p, R = model.tool_pose(data["q"][k])
    np.testing.assert_allclose([table[k, header.index(c)] for c in ("x", "y", "z")], p, atol=1e-15)
    np.testing.assert_allclose(data["tool_R"][k], R, atol=1e-15)
    assert Scenario.load(out / "scenario.toml") == Scenario.load(path).with_values(
        {"duration": 0.6, "controller": "robust"}
    )


def test_a_path_the_arm_cannot_follow_is_refused_before_the_run(capsys, ur5_default, tmp_path):
    path = ur5_default.with_values({"path.p2": [0.0, 0.0, 2.0]}).save(tmp_path / "far.toml")
    assert main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "cannot follow it at t = " in err and "\n" not in err.strip()


def test_saturation_clips_the_applied_torque_and_is_logged():
    """Started off the reference with stiff gains the torque asks for more than the UR5's
    effort limits: the plant gets the clipped torque (its acceleration is the forward dynamics of
    the clipped torque), the log keeps the commanded one and says where the clip acted."""
    model = load_model("ur5")
    sc = default_scenario(model).with_values({"controller": "computed_torque", "duration": 0.01, "dt": 1e-4})
    from coopgen.scenario import prepare
    from coopgen.scenario.build import controller

    _, ref = prepare(sc, model)
    ctrl = controller(sc, model)
    kw = dict(duration=0.01, dt=1e-4, q0=ref.q[0] + 0.2, plant="nominal")
    clipped = simulate(model, ref, ctrl, saturate=True, **kw)
    free = simulate(model, ref, ctrl, **kw)
    effort = model.limits.effort
    assert clipped.saturated is not None and clipped.saturated[0].any() and free.saturated is None
    assert np.any(np.abs(clipped.tau[0]) > effort)
    qdd0 = model.forward_dynamics(clipped.q[0], clipped.qd[0], np.clip(clipped.tau[0], -effort, effort))
    np.testing.assert_allclose((clipped.qd[1] - clipped.qd[0]) / 1e-4, qdd0, rtol=0.05, atol=0.5)
    assert not np.allclose(clipped.q[-1], free.q[-1])
    for engine in ("c", "python"):  # the whole-run C clips as the CasADi engine does
        other = simulate(model, ref, ctrl, saturate=True, engine=engine, **kw)
        reference = simulate(model, ref, ctrl, saturate=True, engine="casadi", **kw)
        np.testing.assert_allclose(other.q, reference.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(other.tau, reference.tau, rtol=1e-9, atol=1e-9)
        assert np.array_equal(other.saturated, reference.saturated)


def test_the_object_keeps_its_grasp_offset_from_arm_1s_tool():
    """'paper': the bar translates with the tool points, its centre midway between the arms'
    contacts, 0.25 m from arm 1's along +y (arm 1's base frame); 'facing': at the nominal pose the
    object is where the description puts it."""
    from coopgen.report.tool import object_origin, poses

    paper = load_model("paper")
    q = np.array([paper.ik(p) for p in ([0.4, -0.3, 0.3], [0.45, 0.1, 0.5], [0.35, 0.0, 0.6])])
    p, R = poses(paper, q)
    np.testing.assert_allclose(object_origin(paper, p, R), p + [0.0, 0.25, 0.0], atol=1e-15)
    facing = load_model("facing")
    p, R = poses(facing, facing.q_nominal[None, :])
    coop = facing.info.cooperative
    expected = np.asarray(coop.object.nominal_origin) - np.asarray(coop.arms[0].base_origin)
    np.testing.assert_allclose(object_origin(facing, p, R)[0], expected, atol=1e-12)
