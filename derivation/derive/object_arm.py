"""One arm of a cell as CasADi SX building blocks in the world frame, printed from its recursive
forms (``recursive.py``: one SX node per tape step).

The arm's base stands at ``origin`` turned by ``yaw`` about the vertical, so gravity stays along
the base's -z, as the recursive forms were derived. In the world frame:

    p_w = o + R_b p(q),   R_w = R_b R(q),   J_w = diag(R_b, R_b) J(q)

with J the 6 x n geometric Jacobian of the tool frame ([v; w] of its origin, base axes), and
J_w'(q, q') the time derivative of J_w as a matrix (the object-space Coriolis matrix needs the
matrix, not only J_w' q'), by differentiating the SX of J_w.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..emit.casadi.tape_printer import tape_function
from .recursive import RecursiveForms


def rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class ArmBlocks:
    """SX Functions of one arm, world frame: ``fk`` q -> (p_w, R_w, J_w); ``jdot`` (q, q') -> J_w';
    ``dyn`` (q, q', pi) -> (H, C, G) with the Christoffel C; ``regressor`` (q, q', v, a) -> Y with
    Y pi = H a + C(q, q') v + G."""

    name: str
    n: int
    n_params: int
    fk: ca.Function
    jdot: ca.Function
    dyn: ca.Function
    regressor: ca.Function

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numbers: (p_w, R_w, J_w) at ``q``."""
        p, R, J = self.fk(q)
        return np.array(p).ravel(), np.array(R), np.array(J)


def arm_blocks(name: str, forms: RecursiveForms, origin: np.ndarray, yaw: float) -> ArmBlocks:
    """The blocks of an arm with recursive forms ``forms`` whose base is at ``origin`` (world),
    turned by ``yaw`` (rad) about the vertical."""
    n, n_params = forms.n, len(forms.param_names)
    Rb = ca.DM(rot_z(yaw))
    o = ca.DM(np.asarray(origin, dtype=float).reshape(3, 1))
    fk_base = tape_function(forms.program("p", "R", "J"), f"{name}_fk_base", ["q"], ["p", "R", "J"])
    q, qd, v, a = (ca.SX.sym(s, n) for s in ("q", "qd", "v", "a"))
    pi = ca.SX.sym("pi", n_params)
    p, R, J = fk_base(q)
    rotate = ca.diagcat(Rb, Rb)
    p_w, R_w, J_w = o + Rb @ p, Rb @ R, rotate @ J
    fk = ca.Function(f"{name}_fk", [q], [p_w, R_w, J_w], ["q"], ["p", "R", "J"])
    jdot = ca.reshape(ca.jacobian(ca.vec(J_w), q) @ qd, 6, n)
    jdot_f = ca.Function(f"{name}_jdot", [q, qd], [jdot], ["q", "qd"], ["Jdot"])
    dyn_tape = tape_function(forms.program("H", "C", "G"), f"{name}_dyn", ["q", "qd", "pi"], ["H", "C", "G"])
    H, C, G = dyn_tape(q, qd, pi)
    dyn = ca.Function(f"{name}_dyn", [q, qd, pi], [H, C, G], ["q", "qd", "pi"], ["H", "C", "G"])
    reg_tape = tape_function(forms.program("Y"), f"{name}_Y", ["q", "qd", "v", "a"], ["Y"])
    Y = reg_tape(q, qd, v, a)
    reg = ca.Function(f"{name}_Y", [q, qd, v, a], [Y], ["q", "qd", "v", "a"], ["Y"])
    return ArmBlocks(name, n, n_params, fk, jdot_f, dyn, reg)
