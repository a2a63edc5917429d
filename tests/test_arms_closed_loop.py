"""UR5 and Panda on their default pose scenarios: both controllers keep the tool within 2 mm and
1 degree of the reference after the first 0.5 s with the plant 30 % off the controller's start, and
V never increases for the adaptive law. An independent plant: MuJoCo's own compiler loads the same
URDF, steps RK4 at the same dt, and coopgen's controller computes the torque each step from
MuJoCo's state; the tracking-error traces agree with coopgen's own plant within 2 % of their peak.

Fast (``make test``): UR5 over 1 s, and MuJoCo against coopgen with the same 1 kHz sampling. Slow
(``make test-slow``): UR5 and Panda over the whole scenario, a per-link +-30 % plant, and MuJoCo
holding each step's torque against coopgen's continuous control.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pytest

from coopgen import load_model
from coopgen.control import NUMPY
from coopgen.report import track
from coopgen.scenario import default_scenario, prepare, run_scenario
from coopgen.scenario.build import controller

POSITION_MM, ANGLE_DEG, SETTLE = 2.0, 1.0, 0.5
URDF = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", {}),
    "panda": ("panda_description/urdf/panda.urdf", {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}),
}


def _urdf(name: str) -> tuple[Path, dict[str, float]]:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    relative, locks = URDF[name]
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))) / relative, locks


def _check_tracking(run) -> tuple[float, float]:
    tool = track(run.model, run.log, run.reference)
    late = run.log.t >= SETTLE
    mm, deg = tool.position_error[late].max() * 1e3, np.degrees(tool.angle_error[late].max())
    assert tool.orientation_task and not run.log.message
    assert mm < POSITION_MM and deg < ANGLE_DEG, (
        f"{run.model.name} {run.log.controller}: {mm:.3g} mm, {deg:.3g} deg"
    )
    if run.log.controller == "adaptive":
        V = run.log.V
        assert np.all(np.diff(V) <= 1e-9 * V.max()), f"V rises by {np.diff(V).max():.3g}"
    return mm, deg


def _per_link(model) -> list[float]:
    """Link k's ten parameters scaled by 1.3 (odd k) or 0.7 (even k): every link stays a rigid
    body (mass, first moment and inertia scale together), the plant 30 % off per parameter."""
    return [1.3 if int(name.rsplit("_", 1)[1]) % 2 else 0.7 for name in model.param_names]


@pytest.mark.parametrize("kind", ["adaptive", "robust"])
def test_ur5_tracks_its_default_pose_scenario(kind):
    sc = default_scenario(load_model("ur5"))
    assert sc.get("plant.scale") == 1.3 and sc.get(f"{kind}.lam") is not None
    _check_tracking(run_scenario(sc.with_values({"controller": kind, "duration": 1.0})))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("kind", ["adaptive", "robust"])
@pytest.mark.parametrize("plant", ["uniform", "per link"])
def test_default_pose_scenarios_track_within_2_mm_and_1_degree(name, kind, plant):
    model = load_model(name)
    sc = default_scenario(model).with_values({"controller": kind})
    if plant == "per link":
        sc = sc.with_values({"plant.scale": _per_link(model)})
    _check_tracking(run_scenario(sc, model=model))


def mujoco_run(name: str, sc, hold: int):
    """The scenario's closed loop with MuJoCo as the plant, the torque (and the adaptive law's rate)
    computed from MuJoCo's state every ``hold`` steps and held in between."""
    from coopgen.plants import MujocoPlant, mujoco_model_from_urdf

    model = load_model(name)
    _, ref = prepare(sc, model)
    urdf, locks = _urdf(name)
    mj = mujoco_model_from_urdf(urdf, locks, dt=sc.data["dt"], gravity=(0.0, 0.0, -model.gravity))
    scale = float(sc.get("plant.scale", 1.0))
    mj.body_mass[:] *= scale  # the plant's parameters: every body's mass and inertia scaled alike
    mj.body_inertia[:] *= scale
    plant = MujocoPlant(mj, model.joint_names)
    plant.set_state(ref.q[0], np.zeros(model.n))
    ctrl = controller(sc, model)
    Q, QD, QDD = ref.q[::2], ref.qd[::2], ref.qdd[::2]
    dt, held = sc.data["dt"], {"k": 0, "x": ctrl.initial_state()}

    def law(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        k = held["k"]
        held["k"] += 1
        if k % hold == 0:
            out = model.controller_step(
                ctrl, q, qd, Q[k], QD[k], QDD[k], held["x"] if len(held["x"]) else None
            )
            held["tau"], held["rate"] = out[0], (out[1] if ctrl.state is not None else None)
        if held["rate"] is not None:  # the held rate over one step, projected as coopgen's engine does
            held["x"] = np.asarray(ctrl.project(NUMPY, held["x"] + dt * held["rate"]))
        return held["tau"]

    steps = int(round(sc.data["duration"] / dt))
    log = plant.run(law, steps)
    return Q[: steps + 1] - log.q


def _traces_agree(name: str, sc, hold: int, within: float) -> float:
    ours = run_scenario(sc).log.e
    theirs = mujoco_run(name, sc, hold)
    peak = np.abs(ours).max()
    worst = np.abs(theirs - ours).max() / peak
    assert peak > 1e-5 and worst < within, f"{name}: traces differ by {worst:.3g} of their peak"
    return worst


def test_mujoco_plant_gives_the_same_errors_with_the_same_sampling():
    """Sampled at 1 kHz on both sides the two plants integrate the same held torques: the traces
    agree to rounding (MuJoCo's and coopgen's dynamics of the URDF are the same mechanism)."""
    pytest.importorskip("mujoco")
    sc = default_scenario(load_model("ur5")).with_values({"duration": 1.0, "control_rate": 1000.0})
    hold = int(round(1.0 / (1000.0 * sc.data["dt"])))
    assert hold >= 2
    _traces_agree("ur5", sc, hold, 1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("kind", ["adaptive", "robust"])
def test_mujoco_plant_torque_each_step_agrees_within_2_percent(name, kind):
    """MuJoCo holds each step's torque (its motors' zero-order hold); coopgen's own loop evaluates
    the law at every RK4 stage. The traces differ by that alone: within 2 % of their peak."""
    pytest.importorskip("mujoco")
    sc = default_scenario(load_model(name)).with_values({"controller": kind})
    _traces_agree(name, sc, 1, 0.02)
