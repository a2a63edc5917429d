"""A cell's closed loop with MuJoCo as the plant: both arms from their URDFs by MuJoCo's compiler,
the box a free body, two weld equality constraints, and coopgen computing every joint torque from
MuJoCo's state. Against the same loop on coopgen's own plant (the cell's model, the controller
sampled at MuJoCo's step): the object's tracking-error traces agree within 5 % of their peak, and
the internal wrench the welds carry is within 5 % of its command.

MuJoCo's welds are soft (impedance at most 0.9999): its accelerations differ from the rigid closed
chain's (which pin.constraintDynamics and the model agree on) by about 0.5 %. That is a floor: with
the controller's model equal to the plant, coopgen's own plant tracks exactly and MuJoCo's errors
are this floor alone (measured: about 3 um on the UR5s, 5 um on the Pandas). Where a law's own
errors are not well above it (the robust law on the Pandas: 0.04 mm peak) the traces can agree only
to the floor, and that is what is checked there."""

from __future__ import annotations

import numpy as np
import pytest
from cells import cell_folder

import coopgen
from coopgen.control import ComputedTorqueController
from coopgen.objectspace import scenario
from coopgen.objectspace.control import ObjectSpace
from coopgen.objectspace.demo import INTERNAL_GAIN, SETTLE
from coopgen.objectspace.simulate import simulate_cell

mujoco = pytest.importorskip("mujoco")
from coopgen.objectspace.mujoco_loop import CellPlant, run_mujoco  # noqa: E402


@pytest.fixture(scope="module", params=["two-ur5", "two-panda"])
def model(request):
    return coopgen.load_model(cell_folder(request.param))


def test_mujoco_state_is_the_models_coordinates(model) -> None:
    plant = CellPlant(model)
    x = model.x_nominal.copy()
    x[:3] += [0.02, -0.01, 0.03]
    plant.start(x)
    x_mj, xi_mj = plant.state()
    assert np.abs(x_mj - x).max() < 1e-12 and np.abs(xi_mj).max() == 0
    # at rest under the split of the gravity force with the true parameters the welds carry the
    # commanded internal wrench, to the soft rows' regularisation (measured 1.5e-4 UR5, 1.6e-3 Panda)
    F = model.g(x)
    tau = np.concatenate(model.distribute(x, np.zeros(model.n), F, scenario.INTERNAL))
    plant.plant.step(tau)
    assert np.abs(model.internal_wrench(x, plant.grasp_wrenches()) - scenario.INTERNAL).max() < 0.01 * 20


def errors(log) -> dict[str, np.ndarray]:
    return {"position": log.position_error, "orientation": log.orientation_error}


@pytest.fixture(scope="module")
def floor(model) -> dict:
    """MuJoCo's own tracking errors when the controller's model is the plant (coopgen's own plant
    then tracks to round-off), and its internal-wrench error without regulation."""
    lam, kd = scenario.gains(model)
    ctrl = ObjectSpace(ComputedTorqueController(lam, kd, "nominal"))
    mj, measured = run_mujoco(model, scenario.demo_path(model), ctrl, internal=scenario.INTERNAL)
    command = np.asarray(scenario.INTERNAL)
    out = {k: float(np.abs(v).max()) for k, v in errors(mj).items()}
    out["internal"] = float(np.abs(measured[1:] - command).max() / np.abs(command).max())
    print(f"{model.name}: MuJoCo's floor {out}")
    return out


@pytest.mark.slow
def test_internal_wrench_is_its_command_without_regulation_when_the_model_is_the_plant(floor) -> None:
    assert floor["internal"] < 0.05
    assert floor["position"] < 1e-5 and floor["orientation"] < 1e-4  # the soft welds' floor is small


@pytest.mark.slow
@pytest.mark.parametrize("law", ["adaptive", "robust", "computed_torque"])
def test_mujoco_tracking_and_internal_wrench_match_the_own_plant(model, floor, law) -> None:
    ctrl = scenario.controllers(model)[law]
    path = scenario.demo_path(model)
    own = simulate_cell(model, path, ctrl, internal=scenario.INTERNAL, sampled=True)
    mj, measured = run_mujoco(model, path, ctrl, internal=scenario.INTERNAL, internal_gain=INTERNAL_GAIN)
    for kind, a in errors(own).items():
        b = errors(mj)[kind]
        peak, diff = np.abs(a).max(), np.abs(a - b).max()
        print(f"{model.name}/{law} {kind}: peak {peak:.3g}, difference {diff:.3g} ({diff / peak:.2%})")
        if peak > 20 * floor[kind]:
            assert diff < 0.05 * peak
        else:  # the law's errors are near MuJoCo's floor: agreement to the floor
            assert diff < 2 * floor[kind]
    settled = mj.t >= SETTLE
    command = np.asarray(scenario.INTERNAL)
    internal = np.abs(measured[settled] - command).max() / np.abs(command).max()
    print(f"{model.name}/{law}: internal wrench within {internal:.2%} of its command after {SETTLE} s")
    assert internal < 0.05
