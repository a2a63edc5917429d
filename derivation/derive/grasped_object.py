"""The object a cooperative system carries: its pose as a function of the first arm's joints, and its
ten standard parameters with what each contributes to the reduced X and G.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..describe.cooperative import CooperativeDescription
from .dynamics import spatial_inertia
from .kinematics import chain_kinematics
from .system import DerivedSystem

OBJECT_PARAMS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


@dataclass
class RawPart:
    """One raw parameter's polynomial and its contribution to the reduced X and G (symbolic)."""

    label: str
    poly: sp.Expr
    X: sp.Matrix
    G: sp.Matrix


def first_arm_frame(desc: CooperativeDescription) -> tuple[sp.Matrix, sp.Matrix]:
    """(R, o): the first arm's base frame in the world; every expression below is in it."""
    return desc.arms[0].R, desc.arms[0].origin


def object_pose(
    desc: CooperativeDescription, arm1: DerivedSystem, q1_nom: np.ndarray
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """The object's frame as a function of q (in frame 1): rotation R_o(q), origin p_o(q), and the
    6 x n Jacobian of its twist [v; w] in its own frame (v of its origin)."""
    R1, o1 = first_arm_frame(desc)
    obj, grasp = desc.obj, desc.grasps[0]
    R_nom = R1.T * obj.R
    q = arm1.q
    n = len(q)
    tool = arm1.tool_position
    if obj.motion == "translation":
        R_o = sp.simplify(R_nom)
        p_o = tool - R_o * grasp.at
        return R_o, p_o, sp.Matrix.vstack(R_o.T * arm1.tool_jacobian, sp.zeros(3, n))
    # Rigid grasp by the first arm: the object is one body with its tool link t, at the pose
    # relative to the link that the nominal configuration gives. Its twist is the link's, moved:
    # w_o = R_rel^T w_t, v_o = R_rel^T (v_t + w_t x p_rel), from the link's body Jacobian.
    arm_desc = desc.arms[0].desc
    kin = chain_kinematics(arm_desc, q)
    t = arm_desc.tool_link
    R_t = kin.rotations[t].subs(arm_desc.quantities)
    o_t = kin.origins[t].subs(arm_desc.quantities)
    R_t_nom = np.array(R_t.subs(dict(zip(q, q1_nom))).evalf(), dtype=float)
    R_rel = R_t_nom.T @ np.array(R_nom.evalf(), dtype=float)
    R_rel[np.abs(R_rel) < 1e-15] = 0.0
    tool_local = np.array(
        sp.Matrix(arm_desc.tool_point).subs(arm_desc.quantities).evalf(), dtype=float
    ).ravel()
    at = np.array(grasp.at.subs(desc.quantities).evalf(), dtype=float).ravel()
    p_rel = tool_local - R_rel @ at  # the object's origin in the link frame
    J_b = sp.Matrix.vstack(R_t.T * o_t.jacobian(sp.Matrix(q)), R_t.T * kin.angular_jacobian(t))
    J_b = J_b.applyfunc(sp.trigsimp)
    skew_p = np.array([[0, -p_rel[2], p_rel[1]], [p_rel[2], 0, -p_rel[0]], [-p_rel[1], p_rel[0], 0]])
    A = np.block([[R_rel.T, -R_rel.T @ skew_p], [np.zeros((3, 3)), R_rel.T]])
    A_s = sp.Matrix(6, 6, lambda i, j: sp.Float(A[i, j]) if A[i, j] != 0 else sp.Integer(0))
    R_rel_s = sp.Matrix(3, 3, lambda i, j: sp.Float(R_rel[i, j]) if R_rel[i, j] != 0 else sp.Integer(0))
    p_rel_s = sp.Matrix([sp.Float(x) if x != 0 else sp.Integer(0) for x in p_rel])
    R_o = R_t * R_rel_s
    p_o = o_t + R_t * p_rel_s
    return R_o, p_o, (A_s * J_b).applyfunc(sp.expand)


def object_parts(desc: CooperativeDescription, R_o, p_o, J_xi, q) -> list[RawPart]:
    """The object's ten standard parameters about its frame origin and their X, G contributions."""
    obj = desc.obj
    m, c = obj.mass, obj.com
    i = obj.inertia
    ic = sp.Matrix([[i["xx"], i["xy"], i["xz"]], [i["xy"], i["yy"], i["yz"]], [i["xz"], i["yz"], i["zz"]]])
    io = ic + m * ((c.T * c)[0, 0] * sp.eye(3) - c * c.T)
    mc = m * c
    polys = [m, mc[0], mc[1], mc[2], io[0, 0], io[0, 1], io[1, 1], io[0, 2], io[1, 2], io[2, 2]]
    g = sp.nsimplify(desc.gravity, rational=True)
    out = []
    for k, label in enumerate(OBJECT_PARAMS):
        e = [sp.Integer(0)] * 10
        e[k] = sp.Integer(1)
        X = (J_xi.T * spatial_inertia(e) * J_xi).applyfunc(sp.expand)
        if k == 0:
            potential = g * p_o[2]
        elif k <= 3:
            potential = g * R_o[2, k - 1]
        else:
            potential = sp.Integer(0)
        G = sp.Matrix([sp.expand(sp.diff(potential, qk)) for qk in q])
        out.append(RawPart(f"object {label}", polys[k], X, G))
    return out
