"""The tape (folding, sharing, dead-code elimination, linear growth), the named parameter map and
its failures, and the base parameters from the numerical regressor."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import robots
import sympy as sp
from coopgen_derive.derive.base_parameters import numeric_base_parameters
from coopgen_derive.derive.recursive import recursive_forms
from coopgen_derive.derive.tape import Tape
from coopgen_derive.derive.tape_compact import compact, cost, shared
from coopgen_derive.describe.arm import ArmDescription, Link, load_arm, parse_arm
from coopgen_derive.describe.fields import DescriptionError, Parameterization
from coopgen_derive.describe.files import read_toml
from coopgen_derive.describe.rotations import exact
from coopgen_derive.emit.casadi.tape_printer import evaluate_batch, tape_function

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "derivation" / "models"


# --- the tape ---------------------------------------------------------------------------------
def test_numbers_fold_and_repeated_expressions_are_shared():
    t = Tape()
    x = t.array("x", 3)
    assert t.let(0 * x[0] + 0) == 0
    assert t.let(1 * x[1]) == x[1]
    assert t.let(sp.Float(0.0) * x[0] * x[1] + x[2]) == x[2]
    a = t.let(x[0] * x[1] + x[2])
    assert t.let(x[2] + x[1] * x[0]) == a  # written once
    assert t.let(-x[0] * x[1] - x[2]) == -a  # and its negation is not a new step
    assert len(t.steps) == 1


def test_dead_code_is_left_out_of_a_program():
    t = Tape()
    x = t.array("x", 2)
    s, c = t.angle(0)
    t.array("q", 1)
    used = t.let(x[0] * s + x[1])
    t.let(x[0] * x[1] * c)  # read by no output
    t.output("y", [[t.let(used * used + x[0])]])
    prog = t.program(["y"])
    assert [sym for sym, _ in prog.steps] == [used, prog.steps[1][0]]
    assert set(prog.angles) == {0} and c not in prog.used and s in prog.used
    value = prog.evaluate({"x": np.array([[2.0, 3.0]]), "q": np.array([[0.5]])})["y"][0, 0, 0]
    u = 2 * np.sin(0.5) + 3
    assert value == pytest.approx(u * u + 2, rel=1e-15)


def random_chain(n: int, seed: int) -> ArmDescription:
    """A chain of n revolute joints with general turns, skew axes and full inertias."""
    rng = np.random.default_rng(seed)
    links = []
    for i in range(n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        links.append(
            Link(
                name=f"j{i}",
                joint_origin=tuple(exact(round(x, 3)) for x in rng.uniform(-0.3, 0.3, 3)),
                joint_rpy=tuple(float(x) for x in rng.uniform(-1, 1, 3)),
                joint_axis=tuple(float(x) for x in axis),
                mass=exact(1.0),
                com=(exact(0.1), exact(0.0), exact(0.02)),
                inertia={
                    k: exact(v)
                    for k, v in dict(xx=0.01, yy=0.02, zz=0.015, xy=0.001, xz=0.0, yz=0.002).items()
                },
            )
        )
    names = [f"p{k}" for k in range(10 * n)]
    return ArmDescription(
        path=Path(f"chain-{n}"), name=f"chain-{n}", title="", gravity=9.81, quantities={}, links=links,
        tool_link=n - 1, tool_point=(exact(0.1), exact(0.0), exact(0.0)),
        parameterization=Parameterization(names=names, expressions=None),
    )  # fmt: skip


def test_the_tape_grows_linearly_with_the_chain():
    """Inverse dynamics and G are O(n) recursions; the tape must not expand them (an expanded
    form grows exponentially with n). H, C and Y have O(n^2) entries and grow no faster."""
    small, large = (recursive_forms(random_chain(n, 1)) for n in (4, 8))
    for output, power in (("tau", 1), ("G", 1), ("H", 2), ("Y", 2), ("C", 2)):
        a, b = len(small.program(output).steps), len(large.program(output).steps)
        assert b <= 2**power * a * 1.3, (output, a, b)


# --- named parameterisations ------------------------------------------------------------------
def paper_arm_with(change) -> ArmDescription:
    path = MODELS / "paper-arm.toml"
    data, _ = read_toml(path)
    data.pop("param_sets")  # sized for the eight parameters
    change(data["parameters"])
    return parse_arm(data, path)


def drop_pi8(p):
    p["names"].remove("pi8")
    del p["expressions"]["pi8"]


def merge_pi4_pi8(p):
    p["names"].remove("pi8")
    del p["expressions"]["pi8"]
    p["expressions"]["pi4"] = "m3*l2*lc3 + m3*lc3"


def duplicate_pi1(p):
    p["names"].append("pi9")
    p["expressions"]["pi9"] = "2*Id"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (drop_pi8, "which no parameter covers"),
        (merge_pi4_pi8, "which no parameter covers"),
        (duplicate_pi1, "linearly dependent"),
    ],
)
def test_a_named_map_that_does_not_exist_is_an_error(change, message):
    desc = paper_arm_with(change)
    with pytest.raises(DescriptionError) as err:
        recursive_forms(desc)
    text = str(err.value)
    assert str(desc.path) in text and "parameters.expressions" in text and message in text
    assert "\n" not in text


def test_the_named_map_keeps_the_quantities_that_place_joints():
    """With l2 substituted, pi3 = 0.16 m3 and pi7 = 0.4 m3 would be multiples of one standard
    parameter; kept symbolic, they land in H and in G respectively, as the derivation has them."""
    forms = recursive_forms(load_arm(MODELS / "paper-arm.toml"))
    names = forms.param_names
    rng = np.random.default_rng(2)
    q, qd, v, a = (rng.uniform(-2, 2, (50, 3)) for _ in range(4))
    Y = forms.regressor_batch(q, qd, v, a)
    G = forms.regressor_batch(q, 0 * qd, 0 * v, 0 * a)
    assert np.abs(G[:, :, names.index("pi3")]).max() == 0  # pi3 = m3 l2^2: inertial only
    assert np.abs(G[:, :, names.index("pi7")]).max() > 1  # pi7 = m3 l2: gravity
    assert np.abs((Y - G)[:, :, names.index("pi7")]).max() == 0


# --- base parameters --------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["paper-arm", "general-3dof", "planar-2link"])
def test_base_parameters_from_the_numerical_regressor_are_the_recorded_ones(name):
    forms = recursive_forms(load_arm(MODELS / f"{name}.toml"))
    recorded = json.loads((ROOT / "generated" / name / "model.json").read_text())["base_parameters"]
    Yf = tape_function(forms.program("Y"), "Y", ["q", "qd", "v", "a"])
    for regressor in (forms.regressor_batch, lambda *x: evaluate_batch(Yf, *x)):
        base = numeric_base_parameters(regressor, forms.n)
        names = forms.param_names
        assert base.expressions(names) == recorded["expressions"]
        assert [names[i] for i in base.independent] == recorded["independent"]
        assert [names[j] for j in base.zero_columns] == recorded["zero_columns"]
        assert len(base.independent) == recorded["rank"]


def test_panda_base_parameters():
    """Pinocchio's regressor at other states has the same rank; the kept columns span it."""
    import pinocchio as pin

    robot = robots.panda()
    start = time.perf_counter()
    forms = recursive_forms(robot.desc)
    built = time.perf_counter()
    base = numeric_base_parameters(forms.regressor_batch, forms.n)
    done = time.perf_counter()
    print(
        f"\npanda: tape {built - start:.2f} s, base parameters {done - built:.2f} s, "
        f"rank {len(base.independent)}"
    )
    rng = np.random.default_rng(9)
    Yp = np.vstack(
        [
            pin.computeJointTorqueRegressor(
                robot.model, robot.data, *(rng.uniform(-3, 3, 7) for _ in range(3))
            )
            for _ in range(80)
        ]
    )
    assert np.linalg.matrix_rank(Yp, tol=1e-9 * np.linalg.norm(Yp, 2)) == len(base.independent)
    # the dependent columns are the kept ones times K, in Pinocchio's regressor too
    residual = Yp[:, base.dependent] - Yp[:, base.independent] @ base.K
    assert np.abs(residual).max() <= 1e-9 * np.abs(Yp).max()


# --- compaction -------------------------------------------------------------------------------
def random_inputs(forms, count: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    values = {k: rng.uniform(-3, 3, (count, forms.n)) for k in ("q", "qd", "v", "a", "qdd", "tau")}
    values["pi"] = np.tile(forms.nominal, (count, 1)) * rng.uniform(0.5, 1.5, (count, len(forms.nominal)))
    return values


@pytest.mark.parametrize("name", ["paper-arm", "planar-2link"])
def test_compaction_keeps_the_values_and_never_costs_more(name):
    forms = recursive_forms(load_arm(MODELS / f"{name}.toml"))
    values = random_inputs(forms, 20, 4)
    chose_expanded = False
    for output in ("H", "C", "G", "Y", "tau", "J", "Jdot_qd"):
        prog = forms.program(output)
        small = compact(prog)
        assert cost(small) <= cost(prog)
        chose_expanded |= cost(small) < cost(shared(prog))
        a, b = prog.evaluate(values)[output], small.evaluate(values)[output]
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max(), output
    assert chose_expanded  # at two or three joints the expansion wins somewhere


def test_shared_steps_keep_the_values():
    robot = robots.panda()
    forms = recursive_forms(robot.desc)
    values = random_inputs(forms, 10, 5)
    for output in ("Y", "qdd"):
        prog = forms.program(output)
        fewer = shared(prog)
        assert cost(fewer) < cost(prog)
        a, b = prog.evaluate(values)[output], fewer.evaluate(values)[output]
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max(), output
