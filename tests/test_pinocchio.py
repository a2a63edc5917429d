"""An independent engine: Pinocchio, built from the same descriptions (conftest.pinocchio_arm), must
give the same H, C, G, inverse dynamics and (standard parameters) regressor at 1000 random states.

Pinocchio's C (computeCoriolisMatrix) is not built from Christoffel symbols but from spatial
algebra; for chains of one-DoF joints it coincides with the Christoffel C, and the comparison
below holds it to that.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from coopgen import load_model

STATES = 1000
TOL = 1e-10
SYSTEMS = ["paper-arm", "general-3dof", "planar-2link"]


def _states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (STATES, n))
    return q, rng.uniform(-3.0, 3.0, (STATES, n)), rng.uniform(-5.0, 5.0, (STATES, n))


@pytest.mark.parametrize("name", SYSTEMS)
def test_dynamics_agree_with_pinocchio(name, pinocchio_arm, evaluate_many):
    model = load_model(name)
    arm = pinocchio_arm(name)
    pm, pd = arm.model, arm.data
    assert pm.nv == model.n
    q, qd, qdd = _states(model.n, 11)
    pi = model.param_sets["nominal"]
    ours = {
        "H": evaluate_many(model, "H", q, pi),
        "C": evaluate_many(model, "C", q, qd, pi),
        "G": evaluate_many(model, "G", q, pi)[:, :, 0],
        "rnea": evaluate_many(model, "inverse_dynamics", q, qd, qdd, pi)[:, :, 0],
    }
    theirs: dict[str, list] = {k: [] for k in ours}
    for x, xd, xdd in zip(q, qd, qdd):
        H = pin.crba(pm, pd, x)
        theirs["H"].append(np.triu(H) + np.triu(H, 1).T)  # crba fills the upper triangle
        theirs["C"].append(pin.computeCoriolisMatrix(pm, pd, x, xd).copy())
        theirs["G"].append(pin.computeGeneralizedGravity(pm, pd, x).copy())
        theirs["rnea"].append(pin.rnea(pm, pd, x, xd, xdd).copy())
    worst = {k: float(np.abs(ours[k] - np.array(theirs[k])).max()) for k in ours}
    print(f"\n{name} vs Pinocchio, worst abs error: " + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))
    assert max(worst.values()) <= TOL, worst
    # One state through the Model API as well (argument handling, shapes).
    np.testing.assert_allclose(model.C(q[0], qd[0]), theirs["C"][0], rtol=0, atol=TOL)
    np.testing.assert_allclose(
        model.inverse_dynamics(q[0], qd[0], qdd[0]), theirs["rnea"][0], rtol=0, atol=TOL
    )


def test_general_arm_standard_parameters_are_pinocchios(pinocchio_arm):
    """The nominal standard parameters (mass, first moments, inertia about the joint frame) are
    Pinocchio's dynamic parameters, in its order."""
    model = load_model("general-3dof")
    pm = pinocchio_arm("general-3dof").model
    expected = np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])
    assert model.n_params == 10 * model.n
    np.testing.assert_allclose(model.param_sets["nominal"], expected, rtol=0, atol=1e-14)


def test_general_arm_regressor_agrees_with_pinocchio(pinocchio_arm, evaluate_many):
    model = load_model("general-3dof")
    arm = pinocchio_arm("general-3dof")
    q, qd, qdd = _states(model.n, 12)
    ours = evaluate_many(model, "Y", q, qd, qd, qdd)
    theirs = np.array(
        [
            pin.computeJointTorqueRegressor(arm.model, arm.data, x, xd, xdd).copy()
            for x, xd, xdd in zip(q, qd, qdd)
        ]
    )
    worst = float(np.abs(ours - theirs).max())
    print(f"\ngeneral-3dof: worst |Y(q, qd, qd, qdd) - Pinocchio regressor| = {worst:.2e}")
    assert worst <= TOL


def test_general_arm_base_parameters_match_pinocchios_regressor(pinocchio_arm):
    """The number of base parameters and the columns that never act, from Pinocchio's regressor."""
    model = load_model("general-3dof")
    arm = pinocchio_arm("general-3dof")
    q, qd, qdd = _states(model.n, 13)
    Yp = np.vstack(
        [
            pin.computeJointTorqueRegressor(arm.model, arm.data, x, xd, xdd).copy()
            for x, xd, xdd in zip(q, qd, qdd)
        ]
    )
    base = dataclasses.asdict(model.info.base_parameters)
    assert (
        np.linalg.matrix_rank(Yp, tol=1e-9 * np.linalg.norm(Yp, 2))
        == base["rank"]
        == len(base["expressions"])
    )
    zero = [model.param_names[j] for j in range(model.n_params) if np.abs(Yp[:, j]).max() < 1e-12]
    assert base["zero_columns"] == zero
