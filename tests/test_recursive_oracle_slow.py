"""The recursive forms that the shipped UR5 and Panda are emitted from equal the Lagrangian oracle
(H from the kinetic energy, the Christoffel C, G from the potential, the regressor by columns),
within 1e-12 relative at 1000 random states. The Lagrangian derivation of a 6- or 7-joint arm takes
about a minute: `make test-slow`."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from coopgen_derive.derive.system import derive_arm
from coopgen_derive.generate import UrdfSelection
from robots import example_robot

import coopgen

ROBOTS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", UrdfSelection(tip="tool0")),
    "panda": (
        "panda_description/urdf/panda.urdf",
        UrdfSelection(
            tip="panda_hand_tcp", locks=(("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0))
        ),
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_shipped_arm_equals_the_lagrangian_oracle(name) -> None:
    file, selection = ROBOTS[name]
    oracle = derive_arm(selection.load(example_robot(file)), lagrangian=True)
    model = coopgen.load_model(name, backend="c")
    assert model.param_names == oracle.param_names
    args = [*oracle.q, *oracle.qd, *oracle.v, *oracle.a, *oracle.pi]
    f = {
        key: sp.lambdify(args, getattr(oracle, key), "numpy", cse=True)
        for key in ("H", "C", "G", "Y", "tool_position", "tool_frame_jacobian")
    }
    rng = np.random.default_rng(5)
    pi = model.param_sets["nominal"]
    worst: dict[str, float] = {}
    for _ in range(1000):
        q, qd, v, a = (rng.uniform(-np.pi, np.pi, model.n) for _ in range(4))
        values = [*q, *qd, *v, *a, *pi]
        ours = {
            "H": model.H(q),
            "C": model.C(q, qd),
            "G": model.G(q).reshape(-1, 1),
            "Y": model.Y(q, qd, v, a),
            "tool_position": model.tool_position(q).reshape(-1, 1),
            "tool_frame_jacobian": model.tool_jacobian(q),
        }
        for key, fn in f.items():
            ref = np.asarray(fn(*values), dtype=float)
            worst[key] = max(
                worst.get(key, 0.0), float(np.abs(ours[key] - ref).max() / max(1.0, np.abs(ref).max()))
            )
    print(f"\n{name}: recursive vs Lagrangian, worst relative: {worst}")
    assert max(worst.values()) <= 1e-12, worst
