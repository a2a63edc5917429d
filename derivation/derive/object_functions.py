"""A cell's functions of ``coopgen.contract`` (kind "cell") as CasADi SX, from the reduction of
``object_space.py`` and the inverse kinematics of ``object_ik.py``.

``cell_outputs`` writes every output over one set of input symbols and given arm joints: the SX of
x that the inverse-kinematics program computes (the saved Functions take x alone), or free symbols
q_arms (the C, which runs the inverse kinematics once per call and hands its joints to each
kernel).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from coopgen.contract import CELL_FUNCTIONS

from ..emit.casadi.printer import contract_function, spd_solve
from .object_ik import arm_joints, closure_residual, split_pose
from .object_space import Cell, distribute, dynamics, measured_internal, motions, pose_rate, regressor


@dataclass
class CellSymbols:
    """The input arrays of the cell's functions (the contract's names)."""

    x: ca.SX
    xi: ca.SX
    v: ca.SX
    a: ca.SX
    xidot: ca.SX
    F: ca.SX
    internal: ca.SX
    wrenches: ca.SX
    pi: ca.SX

    @staticmethod
    def of(cell: Cell) -> CellSymbols:
        n = cell.n
        return CellSymbols(
            x=ca.SX.sym("x", cell.nx),
            xi=ca.SX.sym("xi", n),
            v=ca.SX.sym("v", n),
            a=ca.SX.sym("a", n),
            xidot=ca.SX.sym("xidot", n),
            F=ca.SX.sym("F", n),
            internal=ca.SX.sym("internal", 6),
            wrenches=ca.SX.sym("wrenches", cell.n_wrench),
            pi=ca.SX.sym("pi", cell.n_params),
        )

    def inputs(self) -> dict[str, ca.SX]:
        return dict(self.__dict__)


def cell_outputs(cell: Cell, s: CellSymbols, qs: list[ca.SX]) -> dict[str, dict[str, ca.SX]]:
    """For each function of the contract's CELL_FUNCTIONS, the SX of each of its outputs."""
    arms = motions(cell, s.x, qs, s.xi)
    dyn = dynamics(cell, s.x, arms, s.xi, s.pi)
    Lam, mu, g = dyn["Lambda"], dyn["mu"], dyn["g"]
    _, R_o, _ = split_pose(s.x)
    torques, wrenches, _ = distribute(cell, s.x, arms, s.xi, s.F, s.internal, s.pi, dyn)
    return {
        "cell_arm_configurations": {"q_arms": ca.vertcat(*qs)},
        "cell_closure": {"closure": closure_residual(cell.arms, s.x, qs)},
        "cell_inertia": {"Lambda": Lam},
        "cell_coriolis": {"mu": mu},
        "cell_gravity": {"g": g},
        "cell_regressor": {"Y": regressor(cell, s.x, arms, s.xi, s.v, s.a)},
        "cell_inverse_dynamics": {"F": Lam @ s.xidot + mu @ s.xi + g},
        "cell_forward_dynamics": {"xidot": spd_solve(Lam, s.F - mu @ s.xi - g)},
        "cell_arm_maps": {"W": ca.vertcat(*[m.W for m in arms])},
        "cell_arm_motion": {
            "qd_arms": ca.vertcat(*[m.qd for m in arms]),
            "qdd_arms": ca.vertcat(*[m.W @ s.xidot + m.Wd @ s.xi for m in arms]),
        },
        "cell_distribute": {"arm_torques": torques, "wrenches": wrenches},
        "cell_internal_wrench": {"internal": measured_internal(arms, R_o, s.wrenches)},
        "cell_pose_rate": {"x_rate": pose_rate(cell, s.x, s.xi)},
    }


def cell_functions(cell: Cell) -> dict[str, ca.Function]:
    """The contract's cell functions, each of its inputs alone (the arms' joints from x inside)."""
    s = CellSymbols.of(cell)
    qs = arm_joints(cell.arms, s.x, cell.x_nominal)
    outputs = cell_outputs(cell, s, qs)
    out = {}
    for spec in CELL_FUNCTIONS:
        values = {**s.inputs(), **outputs[spec.name]}
        out[spec.name] = contract_function(spec.name, values)
    return out
