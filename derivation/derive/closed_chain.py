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

from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from coopgen.ik import Branch, PointKinematics, solve_ik

from ..describe.cooperative import CooperativeDescription, load_cooperative
from ..describe.fields import DescriptionError
from .base_parameters import base_parameters, regressor_samples
from .cooperative_info import cooperative_metadata, description_files
from .dynamics import christoffel_matrix, standard_values
from .followers import Follower, build_functions
from .grasped_object import RawPart, first_arm_frame, object_parts, object_pose
from .kinematics import joint_symbols
from .regressor import LinearModel, monomials, rate_symbols, regressor
from .system import DESCRIPTION_FILE, DerivedSystem, derive_arm, with_lagrangian

SINGULAR_RATIO = 1e-6  # smallest / largest singular value of a tool Jacobian at the nominal pose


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
    file = (desc.path.parent / arm.file).resolve()
    if sys_ is not None and sys_.path is not None and sys_.path.resolve() == file:
        return with_lagrangian(sys_)  # the reduction is symbolic in the arms' Lagrangian forms
    # Not among the systems generated in this run (or a different file of the same name).
    return derive_arm(arm.desc, lagrangian=True)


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


def derive_cooperative(path: Path, derived: dict[str, DerivedSystem]) -> DerivedSystem:
    """Derive a cooperative system (kind = "cooperative") from its description."""
    desc = load_cooperative(path)
    systems = [_arm_system(desc, i, derived) for i in range(len(desc.arms))]
    q_nom = _nominal_joints(desc, systems)
    arm1 = systems[0]
    q = joint_symbols(arm1.n)
    qd, v, a = rate_symbols(arm1.n)
    if list(arm1.q) != q:
        raise DescriptionError(f"{path}: arm {desc.arms[0].name!r}: unexpected joint symbols {arm1.q}")

    R_o, p_o, J_xi = object_pose(desc, arm1, q_nom[0])
    R1, o1 = first_arm_frame(desc)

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
    raw += object_parts(desc, R_o, p_o, J_xi, q)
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
    extra = cooperative_metadata(desc, systems, q_nom, followers, grasp_points, q)
    common: dict[str, Any] = dict(
        name=desc.name,
        kind="cooperative",
        source=DESCRIPTION_FILE,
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
        tool_rotation=arm1.tool_rotation,
        tool_frame_jacobian=arm1.tool_frame_jacobian,
        tool_frame_jdot_qd=arm1.tool_frame_jdot_qd,
        gravity=desc.gravity,
        extra=extra,
        path=path,
        joints=arm1.joints,
        description_files=description_files(desc),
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
