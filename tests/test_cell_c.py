"""A cell's standalone C: it builds warning-free as strict C99 and its example's own checks pass
(Y pi against inverse dynamics, forward against inverse dynamics, W^T tau against F, the internal
wrench read back); through the C backend every function equals the saved CasADi Function at random
states, and bad input and out-of-reach poses give the documented errors."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from cells import cell_folder

import coopgen
from coopgen.contract import CELL_FUNCTIONS
from coopgen.errors import EvaluationError, InputError

CELLS = ("two-ur5", "two-panda")
STRICT = "-std=c99 -pedantic -Wall -Wextra -Werror -O0"


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("make") is None, reason="no C toolchain")
@pytest.mark.parametrize("name", CELLS)
def test_the_c_builds_strict_and_its_example_checks_pass(tmp_path, name) -> None:
    folder = cell_folder(name) / "c"
    build = subprocess.run(
        ["make", f"BUILD={tmp_path}", f"CFLAGS={STRICT}"], cwd=folder, capture_output=True, text=True
    )
    assert build.returncode == 0, build.stderr[-3000:]
    run = subprocess.run([str(tmp_path / "example")], capture_output=True, text=True)
    print(run.stdout)
    assert run.returncode == 0 and "|Y pi - F|" in run.stdout


def arguments(model, rng: np.random.Generator, spec) -> list[np.ndarray]:
    x = model.x_nominal.copy()
    x[:3] += rng.uniform(-0.05, 0.05, 3)
    x[7:] += rng.uniform(-0.1, 0.1, model.n - 6)
    values = {"x": x, "pi": model.param_sets["nominal"] * rng.uniform(0.8, 1.2, model.n_params)}
    for a in spec.inputs:
        if a not in values:
            size = {"internal": 6, "wrenches": model.sizes["nw"]}.get(a, model.n)
            values[a] = rng.normal(0, 1, size)
    return [values[a] for a in spec.inputs]


@pytest.mark.slow
@pytest.mark.parametrize("name", CELLS)
def test_the_c_backend_equals_the_casadi_functions(name) -> None:
    folder = cell_folder(name)
    c, cas = coopgen.load_model(folder, backend="c"), coopgen.load_model(folder)
    rng = np.random.default_rng(2)
    for spec in CELL_FUNCTIONS:
        for _ in range(10):
            args = arguments(cas, rng, spec)
            ours, theirs = c.backend.call_all(spec.name, *args), cas.backend.call_all(spec.name, *args)
            for a, b in zip(ours, theirs):
                assert np.abs(a - b).max() <= 1e-10 * max(1.0, np.abs(b).max()), spec.name
    x = cas.x_nominal.copy()
    with pytest.raises(InputError, match="argument 'x' is invalid"):
        c.backend.call("cell_inertia", np.r_[x[:3], 0, 0, 0, 0, x[7:]], cas.param_sets["nominal"])
    with pytest.raises(InputError, match="argument 'xi' is invalid"):
        c.backend.call("cell_coriolis", x, np.full(cas.n, np.nan), cas.param_sets["nominal"])
    far = x.copy()
    far[2] += 3.0
    with pytest.raises(EvaluationError, match="out of the cell's reach"):
        c.backend.call("cell_gravity", far, cas.param_sets["nominal"])
    with pytest.raises(EvaluationError, match="cannot hold both grasps"):
        c.g(far)


@pytest.mark.slow
@pytest.mark.parametrize("name", CELLS)
def test_the_c_controller_steps_are_the_python_laws(name) -> None:
    """Each law's object-space C step (<prefix>_object_<law>_step) against the numpy reference of
    the same ObjectSpace controller: with and without the adaptive law's box, both robust forms."""
    from coopgen.control import AdaptiveController, RobustController
    from coopgen.objectspace import scenario
    from coopgen.objectspace.control import ObjectSpace

    folder = cell_folder(name)
    c, cas = coopgen.load_model(folder, backend="c"), coopgen.load_model(folder)
    lam, kd = scenario.gains(cas)
    p = scenario.parameters(cas)
    laws = [
        *scenario.controllers(cas).values(),
        ObjectSpace(AdaptiveController(lam, kd, p.kpi, p.pi0)),
        ObjectSpace(RobustController(lam, kd, p.pi0, p.rho, scenario.EPS, norm_bound=True)),
    ]
    rng = np.random.default_rng(8)
    for ctrl in laws:
        for _ in range(5):
            x = (
                cas.x_nominal
                + np.r_[rng.uniform(-0.03, 0.03, 3), np.zeros(4), rng.uniform(-0.1, 0.1, cas.n - 6)]
            )
            x_des = (
                cas.x_nominal
                + np.r_[rng.uniform(-0.03, 0.03, 3), rng.uniform(-0.05, 0.05, 4), np.zeros(cas.n - 6)]
            )
            xi, xi_des, xidot_des = (rng.normal(0, 0.3, cas.n) for _ in range(3))
            state = p.pi0 * rng.uniform(0.9, 1.1, cas.n_params) if ctrl.state is not None else None
            ours = c.controller_step(ctrl, x, xi, x_des, xi_des, xidot_des, state)
            theirs = cas.controller_step(ctrl, x, xi, x_des, xi_des, xidot_des, state)
            assert len(ours) == len(theirs)
            for a, b in zip(ours, theirs):
                assert np.abs(a - b).max() <= 1e-9 * max(1.0, np.abs(b).max()), ctrl.name


@pytest.mark.slow
@pytest.mark.parametrize("name", CELLS)
def test_the_whole_run_c_is_the_casadi_engine(name) -> None:
    """<prefix>_object_simulate_<law> against the CasADi engine's graphs of the same loop, for each
    law, at every RK4 stage and sampled; and a start out of reach stops the C run at once."""
    from coopgen.objectspace import scenario
    from coopgen.objectspace.simulate import simulate_cell

    folder = cell_folder(name)
    models = {"c": coopgen.load_model(folder, backend="c"), "casadi": coopgen.load_model(folder)}
    for law in ("adaptive", "robust", "computed_torque"):
        for sampled in (False, True):
            logs = {
                engine: simulate_cell(
                    m,
                    scenario.demo_path(m),
                    scenario.controllers(m)[law],
                    scenario.parameters(m).true,
                    0.3,
                    internal=scenario.INTERNAL,
                    sampled=sampled,
                    engine=engine,
                )  # fmt: skip
                for engine, m in models.items()
            }
            c, cas = logs["c"], logs["casadi"]
            assert sorted(c.signals) == sorted(cas.signals) and len(c.t) == 301
            pairs = [(getattr(c, k), getattr(cas, k)) for k in ("x", "xi", "F", "V", "tau_arms")]
            pairs += [(c.signals[k], cas.signals[k]) for k in cas.signals]
            for a, b in pairs:
                assert np.abs(a - b).max() <= 1e-9 * max(1.0, np.abs(b).max()), (law, sampled)
    m = models["c"]
    far = m.x_nominal.copy()
    far[2] += 3.0
    ctrl = scenario.controllers(m)["computed_torque"]
    with pytest.raises(
        FloatingPointError, match=r"left the cell's workspace by t = 0.000 s \(C error -102\)"
    ):
        simulate_cell(m, scenario.demo_path(m), ctrl, duration=0.01, x0=far, engine="c")
    spec_args = [m.x_nominal, np.zeros(m.n), ctrl.law_of.pi0, ctrl.law_of.lam, ctrl.law_of.kd]
    ref = [np.tile(m.x_nominal, (3, 1)), np.zeros((3, m.n)), np.zeros((3, m.n))]
    with pytest.raises(InputError, match="argument 'dt' is invalid"):
        m.backend.run(
            "object_simulate_computed_torque", *spec_args, *ref, m.param_sets["nominal"], -1.0, 1, 1, 0
        )
