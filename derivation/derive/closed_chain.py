"""The cooperative closed chain: n arms and one object, reduced to the first arm's joints.

Corrected Eqs. 1-8. With the reduced coordinates q = q_1 (the first arm's joints), every other
part of the chain is a function of q: the object's pose (through the first arm's grasp) and each
other arm's joints q_i = phi_i(q) (its tool point must stay on its contact point), with
q_i' = W_i q', W_i = d phi_i / dq. D'Alembert's principle on the constrained motion gives

    X(q) q'' + C_r(q, q') q' + G_r(q) = sum_i W_i^T P_i,
    X   = H_1 + sum_i W_i^T H_i W_i + J_o^T M_o J_o,
    C_r = C_1 + sum_i (W_i^T C_i W_i + W_i^T H_i W_i') + (object),   G_r = G_1 + sum_i W_i^T G_i + G_o,

where J_o maps q' to the object's twist. X' - 2 C_r is skew for this C_r (each W^T (H' - 2C) W is,
and W'^T H W - W^T H W' is), and everything is linear in the arms' and the object's inertial
parameters. The printed Eqs. 6/8 keep H_1 and the object only: arms 2..n are missing.

Where phi_i is the identity (the paper's layout: identical arms, the object translating) the whole
reduction is symbolic. Where phi_i needs inverse kinematics ("facing") the arm's part is built in
CasADi (``cooperative_casadi.py``) from the arm's own derived functions; the first arm and the
object stay symbolic.

Parameters. Every raw parameter (each arm's own named parameters, the object's ten standard
parameters about its frame origin) is a polynomial in named quantities; the cooperative file's
``[parameters]`` are polynomials in the same quantities. Each raw parameter is written exactly as a
linear combination of the cooperative ones by matching monomials, so "pi_4 = 2 m3 l2 lc3" for two
identical arms is checked, not assumed, and a parameterisation that misses a term is an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from coopgen.ik import Branch, PointKinematics, solve_ik

from ..describe.cooperative import CooperativeDescription, load_cooperative
from ..describe.fields import DescriptionError
from .base_parameters import base_parameters, regressor_samples
from .dynamics import christoffel_matrix, spatial_inertia, standard_values
from .followers import Follower, build_functions
from .kinematics import chain_kinematics, joint_symbols
from .regressor import LinearModel, monomials, rate_symbols, regressor
from .system import DerivedSystem, derive_arm

SINGULAR_RATIO = 1e-6  # smallest / largest singular value of a tool Jacobian at the nominal pose
OBJECT_PARAMS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


@dataclass
class RawPart:
    """One raw parameter's polynomial and its contribution to the reduced X and G (symbolic)."""

    label: str
    poly: sp.Expr
    X: sp.Matrix
    G: sp.Matrix


def point_kinematics(sys_: DerivedSystem) -> PointKinematics:
    """The arm's tool point and Jacobian as numeric callables, for the shared inverse kinematics."""
    position = sp.lambdify([sys_.q], sys_.tool_position, "numpy")
    jacobian = sp.lambdify([sys_.q], sys_.tool_jacobian, "numpy")
    branch = sys_.extra.get("ik_branch")
    return PointKinematics(
        n=sys_.n,
        position=lambda q: np.asarray(position(q), dtype=float).reshape(3),
        jacobian=lambda q: np.asarray(jacobian(q), dtype=float),
        name=repr(sys_.name),
        branch=Branch(branch["joint"], branch["sign"]) if branch else None,
    )


def _arm_system(desc: CooperativeDescription, i: int, derived: dict[str, DerivedSystem]) -> DerivedSystem:
    arm = desc.arms[i]
    sys_ = derived.get(arm.desc.name)
    if sys_ is not None and sys_.source_sha256 == arm.desc.sha256:
        return sys_
    # Not among the systems generated in this run (or a different file of the same name).
    return derive_arm(arm.desc, str(desc.path.parent / arm.file))


def _nominal_joints(desc: CooperativeDescription, systems: list[DerivedSystem]) -> list[np.ndarray]:
    """Each arm's joints at the nominal object pose: its tool point on its grasp point, on the
    arm's preferred inverse-kinematics branch. Unreachable contacts and singular poses are errors."""
    obj = desc.obj
    out = []
    for i, (arm, grasp, sys_) in enumerate(zip(desc.arms, desc.grasps, systems)):
        world = obj.origin + obj.R * grasp.at
        local = np.array((arm.R.T * (world - arm.origin)).evalf(), dtype=float).reshape(3)
        ik = point_kinematics(sys_)
        try:
            q = solve_ik(ik, local)
        except ValueError as exc:
            raise desc.fail(
                f"grasps[{i}].at",
                [float(x) for x in grasp.at],
                f"arm {arm.name!r} cannot reach this contact at the nominal pose (object.nominal): "
                f"the point {np.round(local, 6).tolist()} in its base frame; {exc}",
            ) from None
        s = np.linalg.svd(ik.jacobian(q), compute_uv=False)
        if s[-1] < SINGULAR_RATIO * max(s[0], 1e-300):
            raise desc.fail(
                "object.nominal",
                [float(x) for x in obj.origin],
                f"arm {arm.name!r} is singular at the nominal pose (q = {np.round(q, 6).tolist()}, "
                f"singular values of its tool Jacobian {s.tolist()}): its joints are not a function "
                "of the contact point there",
            )
        out.append(q)
    return out


def _frame1(desc: CooperativeDescription) -> tuple[sp.Matrix, sp.Matrix]:
    """(R, o): the first arm's base frame in the world; every expression below is in it."""
    return desc.arms[0].R, desc.arms[0].origin


def _object_pose(
    desc: CooperativeDescription, arm1: DerivedSystem, q1_nom: np.ndarray
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """The object's frame as a function of q (in frame 1): rotation R_o(q), origin p_o(q), and the
    6 x n Jacobian of its twist [v; w] in its own frame (v of its origin)."""
    R1, o1 = _frame1(desc)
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


def _object_raw(desc: CooperativeDescription, R_o, p_o, J_xi, q) -> list[RawPart]:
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


def _arm_raw(desc: CooperativeDescription, i: int, sys_: DerivedSystem) -> list[RawPart]:
    """Arm i's own parameters (as its description names them), with its H_k and G_k as they
    enter the reduced model when phi_i is the identity."""
    arm_desc = desc.arms[i].desc
    if arm_desc.parameterization.expressions is not None:
        polys = list(arm_desc.parameterization.expressions)
    else:
        polys = [v for link in standard_values(arm_desc) for v in link]
    name = desc.arms[i].name
    return [
        RawPart(f"arm {name} {pname}", poly, hk, gk)
        for pname, poly, hk, gk in zip(sys_.param_names, polys, sys_.linear.H_k, sys_.linear.G_k)
    ]


class ParameterMatch:
    """Raw parameters as exact linear combinations of the cooperative parameters."""

    def __init__(self, desc: CooperativeDescription):
        self.desc = desc
        self.quantities = set(desc.quantities)
        exprs = desc.parameterization.expressions
        assert exprs is not None
        self.monos = [monomials(e, self.quantities) for e in exprs]
        for name, monos in zip(desc.parameterization.names, self.monos):
            if any(not c.is_number for c in monos.values()):
                raise desc.fail(
                    f"parameters.expressions.{name}",
                    str(exprs[desc.parameterization.names.index(name)]),
                    "not a polynomial in the quantities",
                )
        self.basis = sorted({m for monos in self.monos for m in monos}, key=sp.default_sort_key)
        self.A = sp.Matrix([[monos.get(m, 0) for monos in self.monos] for m in self.basis])
        if self.A.rank() < len(exprs):
            raise desc.fail(
                "parameters.expressions", [str(e) for e in exprs], "the parameters are linearly dependent"
            )
        self.left_inverse = (self.A.T * self.A).inv() * self.A.T

    def row(self, label: str, poly: sp.Expr) -> sp.Matrix:
        """The 1 x K row b with poly = b . pi (exactly), or an error naming the raw parameter."""
        monos = monomials(poly, self.quantities)
        uncovered = [m for m, c in monos.items() if m not in self.basis and sp.expand(c) != 0]
        if uncovered:
            raise self.desc.fail(
                "parameters.expressions",
                dict(
                    zip(
                        self.desc.parameterization.names,
                        [str(e) for e in self.desc.parameterization.expressions or []],
                    )
                ),
                f"{label} = {poly} contains the term {uncovered[0]}, which no parameter covers",
            )
        b = sp.Matrix([monos.get(m, 0) for m in self.basis])
        x = self.left_inverse * b
        if (self.A * x - b).applyfunc(sp.nsimplify) != sp.zeros(len(self.basis), 1):
            raise self.desc.fail(
                "parameters.expressions",
                [str(e) for e in self.desc.parameterization.expressions or []],
                f"{label} = {poly} is not a linear combination of the parameters",
            )
        return x.T


def _is_identity(
    follower_contact: sp.Matrix, sys_i: DerivedSystem, q: list[sp.Symbol], q1_nom, qi_nom
) -> bool:
    """phi_i(q) = q when arm i's tool point at q is its contact point for every q (identical arms
    whose bases are offset as their contacts are) and the nominal poses agree (same branch)."""
    if sys_i.n != len(q) or not np.allclose(q1_nom, qi_nom, atol=1e-9):
        return False
    diff = sys_i.tool_position.subs(dict(zip(sys_i.q, q))) - follower_contact
    f = sp.lambdify([q], diff, "numpy")
    rng = np.random.default_rng(0)
    return all(
        np.max(np.abs(np.asarray(f(rng.uniform(-np.pi, np.pi, len(q))), dtype=float))) < 1e-12
        for _ in range(20)
    )


def derive_cooperative(path: Path, source: str, derived: dict[str, DerivedSystem]) -> DerivedSystem:
    """Derive a cooperative system (kind = "cooperative") from its description."""
    desc = load_cooperative(path)
    systems = [_arm_system(desc, i, derived) for i in range(len(desc.arms))]
    q_nom = _nominal_joints(desc, systems)
    arm1 = systems[0]
    q = joint_symbols(arm1.n)
    qd, v, a = rate_symbols(arm1.n)
    if list(arm1.q) != q:
        raise DescriptionError(f"{path}: arm {desc.arms[0].name!r}: unexpected joint symbols {arm1.q}")

    R_o, p_o, J_xi = _object_pose(desc, arm1, q_nom[0])
    R1, o1 = _frame1(desc)

    followers = []
    for i in range(1, len(desc.arms)):
        arm = desc.arms[i]
        contact_1 = p_o + R_o * desc.grasps[i].at  # frame 1
        R_1i = R1.T * arm.R
        o_1i = R1.T * (arm.origin - o1)
        contact = (R_1i.T * (contact_1 - o_1i)).applyfunc(sp.expand)
        identity = _is_identity(contact, systems[i], q, q_nom[0], q_nom[i])
        followers.append(Follower(i, systems[i], contact, q_nom[i], identity))

    match = ParameterMatch(desc)
    raw: list[RawPart] = list(_arm_raw(desc, 0, arm1))
    for f in followers:
        if f.identity:
            raw += _arm_raw(desc, f.index, f.system)
    raw += _object_raw(desc, R_o, p_o, J_xi, q)
    K = len(desc.parameterization.names)
    n = arm1.n
    H_k = [sp.zeros(n, n) for _ in range(K)]
    G_k = [sp.zeros(n, 1) for _ in range(K)]
    for part in raw:
        if part.X == sp.zeros(n, n) and part.G == sp.zeros(n, 1):
            continue  # e.g. the inertia of an object that only translates: any value is consistent
        b = match.row(part.label, part.poly)
        for k in range(K):
            if b[k] != 0:
                H_k[k] += b[k] * part.X
                G_k[k] += b[k] * part.G
    for f in followers:
        if not f.identity:
            rows = [match.row(p.label, p.poly) for p in _arm_raw(desc, f.index, f.system)]
            f.raw_map = sp.Matrix.vstack(*rows)
    H_k = [h.applyfunc(sp.expand) for h in H_k]
    G_k = [g.applyfunc(sp.expand) for g in G_k]
    exprs = desc.parameterization.expressions or []
    nominal = [float(e.subs(desc.quantities)) for e in exprs]
    lin = LinearModel(q, list(desc.parameterization.names), H_k, G_k, nominal)
    pi = lin.pi_symbols()

    grasp_points = [p_o + R_o * g.at for g in desc.grasps]  # frame 1
    extra = _metadata(desc, systems, q_nom, followers, grasp_points, q)
    common: dict[str, Any] = dict(
        name=desc.name,
        kind="cooperative",
        source=source,
        source_sha256=desc.sha256,
        q=q,
        qd=qd,
        v=v,
        a=a,
        pi=pi,
        param_names=lin.param_names,
        param_sets={"nominal": nominal, **desc.param_sets},
        linear=lin,
        tool_position=arm1.tool_position,
        tool_jacobian=arm1.tool_jacobian,
        tool_jdot_qd=arm1.tool_jdot_qd,
        gravity=desc.gravity,
        extra=extra,
        path=path,
    )
    H_s = lin.H(pi)
    C_s = christoffel_matrix(H_s, q, qd)
    G_s = lin.G(pi)
    Y_s = regressor(lin, qd, v, a)
    if all(f.identity for f in followers):
        functions = build_functions(desc, systems, followers, grasp_points, q, qd, v, a, pi, None, q_nom[0])
        base = base_parameters(regressor_samples(Y_s, [q, qd, v, a]))
        return DerivedSystem(H=H_s, C=C_s, G=G_s, Y=Y_s, base=base, functions=functions, **common)
    symbolic = {"H": H_s, "C": C_s, "G": G_s, "Y": Y_s}
    functions = build_functions(desc, systems, followers, grasp_points, q, qd, v, a, pi, symbolic, q_nom[0])
    base = base_parameters(_casadi_regressor_samples(functions, q_nom[0]))
    # The identified relations are exact in theory; remove the round-off of the numerical solves.
    base.K = np.where(np.abs(base.K - np.round(base.K, 9)) < 1e-9, np.round(base.K, 9), base.K)
    return DerivedSystem(H=None, C=None, G=None, Y=None, base=base, functions=functions, **common)


def _casadi_regressor_samples(functions, q_nom: np.ndarray, count: int = 80, seed: int = 1) -> np.ndarray:
    """Stacked Y at random states near the nominal pose, where the followers' joints exist."""
    rng = np.random.default_rng(seed)
    n = len(q_nom)
    rows = []
    while len(rows) < count:
        q = q_nom + rng.uniform(-0.3, 0.3, n)
        if np.max(np.abs(np.asarray(functions["constraint_residual"](q)))) > 1e-12:
            continue
        args = [
            q,
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-np.pi, np.pi, n),
        ]
        rows.append(np.asarray(functions["Y"](*args), dtype=float))
    return np.vstack(rows)


def _metadata(desc, systems, q_nom, followers, grasp_points, q) -> dict[str, Any]:
    obj = desc.obj
    R1, o1 = _frame1(desc)
    arms = []
    for i, (arm, grasp, sys_) in enumerate(zip(desc.arms, desc.grasps, systems)):
        if i == 0:
            follows = "reduced coordinates"
        else:
            follows = "identity" if followers[i - 1].identity else "inverse kinematics"
        arms.append(
            {
                "name": arm.name,
                "system": sys_.name,
                "description": arm.file,
                "n_joints": sys_.n,
                "base_origin": [float(x) for x in arm.origin],
                "base_yaw": float(arm.yaw),
                "grasp": {"type": grasp.kind, "at": [float(x) for x in grasp.at]},
                "q_nominal": [float(x) for x in q_nom[i]],
                "joints": follows,
            }
        )
    mass = desc.numeric(obj.mass)
    meta: dict[str, Any] = {
        "cooperative": {
            "frame": f"base of arm {desc.arms[0].name!r} (the paper's absolute frame)",
            "arms": arms,
            "object": {
                "mass": mass,
                "com": [desc.numeric(x) for x in obj.com],
                "inertia": {k: desc.numeric(vv) for k, vv in obj.inertia.items()},
                "motion": obj.motion,
                "nominal_origin": [float(x) for x in obj.origin],
            },
            "sharing": "equal" if all(f.identity for f in followers) else "minimum-norm",
            "object_mass_parameter": _object_mass_parameter(desc),
            "squeeze": "along the contact line from the first arm's grasp point to the second's; "
            "positive compresses the object"
            if len(desc.arms) == 2
            else None,
        },
    }
    if desc.friction_mu is not None:
        # Friction alone carries the weight when the two contacts' friction forces add up to it.
        meta["cooperative"]["friction"] = {
            "mu": desc.friction_mu,
            "squeeze_to_hold_N": mass * desc.gravity / (2 * desc.friction_mu),
        }
    branch = systems[0].extra.get("ik_branch")
    if branch is not None:
        meta["ik_branch"] = branch
    return meta


def _object_mass_parameter(desc: CooperativeDescription) -> str | None:
    """The parameter whose polynomial is the object's mass (a payload adds to it), if one is."""
    for name, expr in zip(desc.parameterization.names, desc.parameterization.expressions or []):
        if sp.expand(expr - desc.obj.mass) == 0:
            return name
    return None
