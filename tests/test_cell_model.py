"""CellModel, what load_model gives for a cell: its sizes and names, the joint-space names in object
coordinates, argument checks that name the argument, poses out of reach, the pose rate, the
quaternion's length, and the wrench split's identities."""

from __future__ import annotations

import numpy as np
import pytest
from cells import cell_folder

import coopgen
from coopgen.control import NUMPY
from coopgen.errors import EvaluationError, InputError
from coopgen.objectspace import CellModel
from coopgen.objectspace.geometry import axis_angle, quaternion_matrix, quaternion_of


@pytest.fixture(scope="module", params=["two-ur5", "two-panda"])
def model(request) -> CellModel:
    return coopgen.load_model(cell_folder(request.param))


def test_sizes_names_and_the_joint_space_names(model) -> None:
    k = 2 if model.name == "two-panda" else 0
    assert isinstance(model, CellModel) and (model.n, model.nx) == (6 + k, 7 + k)
    assert model.arm_names == ["left", "right"] and sum(model.arm_sizes) == model.m
    assert model.n_params == sum(model.arm_sizes) * 10 + 10 and len(model.base_parameters) < model.n_params
    assert model.param_names[-10:][0] == "object_m" and model.param_sets["nominal"][-10] == 2.0
    x = model.x_nominal
    xi = np.linspace(-0.3, 0.3, model.n)
    assert np.array_equal(model.H(x), model.Lambda(x)) and np.array_equal(model.C(x, xi), model.mu(x, xi))
    assert np.array_equal(model.G(x), model.g(x))
    assert model.posture == (["left.panda_joint3", "right.panda_joint3"] if k else [])


def test_arguments_are_checked_and_named(model) -> None:
    x = model.x_nominal
    with pytest.raises(InputError, match=rf"x: expected shape \({model.nx},\)"):
        model.Lambda(x[:-1])
    with pytest.raises(InputError, match="the quaternion x\\[3:7\\] is zero"):
        model.g(np.r_[x[:3], 0, 0, 0, 0, x[7:]])
    with pytest.raises(InputError, match="xi: contains a non-finite value"):
        model.mu(x, np.full(model.n, np.nan))
    with pytest.raises(InputError, match=r"internal: expected shape \(6,\)"):
        model.distribute(x, np.zeros(model.n), model.g(x), np.zeros(5))
    far = x.copy()
    far[2] += 3.0
    with pytest.raises(EvaluationError, match="cannot hold both grasps"):
        model.arm_configurations(far)
    with pytest.raises(EvaluationError, match="outside the cell's workspace"):
        model.forward_dynamics(far, np.zeros(model.n), np.zeros(model.n))


def test_a_quaternions_length_does_not_matter(model) -> None:
    x = model.x_nominal.copy()
    x[:3] += [0.03, 0.02, -0.01]
    scaled = x.copy()
    scaled[3:7] *= 3.0
    xi = np.linspace(-0.3, 0.3, model.n)
    assert np.abs(model.mu(x, xi) - model.mu(scaled, xi)).max() < 1e-12 * np.abs(model.mu(x, xi)).max()
    assert (
        np.abs(
            np.concatenate(model.arm_configurations(scaled)) - np.concatenate(model.arm_configurations(x))
        ).max()
        < 1e-12
    )


def test_pose_rate_is_the_derivative_of_the_motion(model) -> None:
    rng = np.random.default_rng(4)
    R0 = axis_angle(np.array([0.0, 0.6, 0.8]), 0.4)
    x = np.r_[model.x_nominal[:3], quaternion_of(R0), model.x_nominal[7:]]
    xi = rng.normal(0, 1, model.n)
    w = xi[3:6]

    def at(t: float) -> np.ndarray:
        R = axis_angle(w / np.linalg.norm(w), t * np.linalg.norm(w)) @ R0
        q = quaternion_of(R)
        return np.r_[x[:3] + t * xi[:3], q if q @ x[3:7] > 0 else -q, x[7:] + t * xi[6:]]

    h = 1e-6
    assert np.abs(model.pose_rate(x, xi) - (at(h) - at(-h)) / (2 * h)).max() < 1e-8
    assert np.allclose(
        quaternion_matrix(NUMPY, at(0.3)[3:7]),
        axis_angle(w / np.linalg.norm(w), 0.3 * np.linalg.norm(w)) @ R0,
    )


def test_the_split_gives_the_generalized_force_and_the_internal_wrench(model) -> None:
    rng = np.random.default_rng(6)
    x = model.x_nominal.copy()
    for _ in range(10):
        xi, F, y = rng.normal(0, 0.5, model.n), model.g(x) + rng.normal(0, 5, model.n), rng.normal(0, 10, 6)
        tau, wrenches = model.split_wrenches(x, xi, F, y)
        W = np.vstack(model.arm_maps(x))
        assert np.abs(W.T @ np.concatenate(tau) - F).max() < 1e-10 * np.abs(F).max()
        assert np.abs(model.internal_wrench(x, np.concatenate(wrenches)) - y).max() < 1e-10 * np.abs(y).max()
        # without the internal wrench the grasp wrenches are the minimum-norm ones
        _, plain = model.split_wrenches(x, xi, F)
        assert np.linalg.norm(np.concatenate(plain)) < np.linalg.norm(np.concatenate(wrenches))
        assert np.abs(model.internal_wrench(x, np.concatenate(plain))).max() < 1e-10 * np.abs(F).max()


def test_the_joint_space_loop_and_scenarios_refuse_a_cell_by_name(model, tmp_path, capsys) -> None:
    """A cell runs in object space: the joint-space loop, its defaults and a joint-space scenario
    file naming a cell are refused in one line that says how it runs."""
    from coopgen.cli import main
    from coopgen.scenario import derived_scenario

    ctrl = coopgen.ComputedTorqueController(lam=[1.0] * model.n, kd=[1.0] * model.n, pi0="nominal")
    with pytest.raises(InputError, match=rf"model: '{model.name}' is a cell .*simulate_cell"):
        coopgen.simulate(model, None, ctrl, duration=0.1)
    with pytest.raises(InputError, match=rf"system '{model.name}' is a cell"):
        derived_scenario(model)
    scenario = tmp_path / "cell.toml"
    scenario.write_text(
        f'system = "{model.folder}"\ncontroller = "computed_torque"\nduration = 1.0\ndt = 1e-3\n'
        '[path]\nkind = "line"\np1 = [0, 0, 0]\np2 = [0.1, 0, 0]\nT = 1.0\n'
        '[computed_torque]\nlam = 1.0\nkd = 1.0\npi0 = "nominal"\n'
    )
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"'{model.name}' is a cell" in err
    assert 'kind = "cell"' in err
    assert f"coopgen simulate --system {model.name}" in err
    assert not (tmp_path / "run").exists()


def test_info_names_a_cells_coordinates_and_joints(model, capsys) -> None:
    from coopgen.cli import main

    assert main(["info", str(model.folder)]) == 0
    first, *rest = capsys.readouterr().out.splitlines()
    assert f"x {model.nx} / xi {model.n} coordinates" in first and f"{model.m} arm joints" in first
    assert any(line.startswith("arm joints =") for line in rest)
