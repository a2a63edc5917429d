# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 2. The cooperative system: two arms, one object, three degrees of freedom
#
# The paper's subject is two 3-DoF arms carrying one object "with no relative motion among the
# grippers and the object" (Section III). This notebook answers: what does that mean for arms that
# cannot orient their grippers, how does the closed chain reduce to the joints of one arm, why the
# paper's parameter vector carries a factor 2, and how the same reduction handles a second layout
# where the other arm follows by inverse kinematics. Formulas are rendered from the pipeline's
# objects (`derivation/derive/closed_chain.py` and the generated functions), as in notebook 1.

# %%
import copy
import dataclasses
import time
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from coopgen_derive.derive import closed_chain as cooperative
from coopgen_derive.derive.kinematics import chain_kinematics
from coopgen_derive.derive.system import derive_arm
from coopgen_derive.describe.arm import load_arm
from coopgen_derive.describe.cooperative import (
    GRASP_KINDS,
    MOTIONS,
    load_cooperative,
    mobility,
    parse_cooperative,
)
from coopgen_derive.describe.fields import DescriptionError
from coopgen_derive.notebooks.render import equation, latex, markdown, table, tidy_matrix, vanishes

import coopgen

t_start = time.perf_counter()
ARM, PAPER, FACING = (Path(f"derivation/models/{n}.toml") for n in ("paper-arm", "paper", "facing"))
arm_desc = load_arm(ARM)
arm = derive_arm(arm_desc, lagrangian=True)
paper = cooperative.derive_cooperative(PAPER, {arm.name: arm})
descs = {name: load_cooperative(path) for name, path in (("paper", PAPER), ("facing", FACING))}
q, qd, v, a = paper.q, paper.qd, paper.v, paper.a
print(f"derived {arm.name} and {paper.name} in {time.perf_counter() - t_start:.1f} s")

# %% [markdown]
# ## Counting freedoms
#
# Each arm has 3 joints; a free object has 6 pose coordinates. A rigid grasp removes 6 of them (no
# relative motion at all), a point (spherical) contact 3 (the contact points coincide). The closed
# chain must have exactly as many degrees of freedom as the arm whose joints we keep, 3. Counting
# (Grübler; the derivation's own `mobility`) for the readings of "no relative motion":


# %%
def variant(path: Path, grasp_types: list[str], motion: str) -> dict:
    with path.open("rb") as fh:
        data = tomllib.load(fh)
    data = copy.deepcopy(data)
    for g, kind in zip(data["grasps"], grasp_types):
        g["type"] = kind
    data["object"]["motion"] = motion
    return data


cases = [
    ("two rigid grasps", ["rigid", "rigid"], "free"),
    ("two point contacts, object free", ["point", "point"], "free"),
    ('two point contacts, object translates ("paper")', ["point", "point"], "translation"),
    ('rigid + point contact ("facing" grasps)', ["rigid", "point"], "free"),
]
rows = []
base_desc = descs["paper"]
for label, kinds, motion in cases:
    grasps = [dataclasses.replace(g, kind=kind) for g, kind in zip(base_desc.grasps, kinds)]
    obj = dataclasses.replace(base_desc.obj, motion=motion)
    dof = mobility(base_desc.arms, obj, grasps)
    rows.append(
        [
            label,
            sum(ar.n for ar in base_desc.arms),
            MOTIONS[motion],
            " + ".join(str(GRASP_KINDS[k]) for k in kinds),
            dof,
        ]
    )
table(["grasps", "arm joints", "object coordinates", "constraints", "degrees of freedom"], rows)

# %% [markdown]
# Two rigid grasps leave nothing to move: a 3-DoF arm can place its gripper but not orient it, so
# holding the object rigidly with both is possible only in isolated poses. Two point contacts leave
# 6: the bar's 3 translations, 2 turns of the contact line (which the arms drive) and a spin about
# that line on which no force acts (the centre of mass lies on it). The paper's system is the motion
# in which the bar only translates: then the two tool points keep their offset, both arms move
# alike ($q_b = q_a$) and equal torque sharing keeps the system on that motion by symmetry. The
# description states it (`object.motion = "translation"`), and the validation refuses the other
# readings with a message that names the field:

# %%
for label, kinds, motion in cases[:2]:
    try:
        parse_cooperative(variant(PAPER, kinds, motion), PAPER)
    except DescriptionError as exc:
        markdown(f"- *{label}*: `{exc}`")
    else:
        raise AssertionError(f"{label}: accepted")

# %% [markdown]
# ## The two layouts
#
# `"paper"`: identical arms side by side, same heading, each holding one end of a bar at its tool
# point. `"facing"`: the arms face each other; arm A holds the object rigidly (so the object turns
# with A's last link), arm B touches it at a point and follows by inverse kinematics. At their
# nominal poses (from the generated metadata):

# %%
models = {name: coopgen.load_model(name) for name in ("paper", "facing")}
rows = []
for name, model in models.items():
    meta = dataclasses.asdict(model.info.cooperative)
    for ar in meta["arms"]:
        rows.append(
            [
                name,
                ar["name"],
                ar["base_origin"],
                f"{np.degrees(ar['base_yaw']):.0f} deg",
                ar["grasp"]["type"],
                np.round(ar["q_nominal"], 4).tolist(),
                ar["joints"],
            ]
        )
table(
    ["system", "arm", "base origin (m)", "base yaw", "grasp", "nominal joints (rad)", "joints follow"], rows
)

kin = chain_kinematics(arm_desc)
points_f = sp.lambdify([kin.q], sp.Matrix.hstack(*kin.origins, kin.tool_position).subs(arm_desc.quantities))
fig = plt.figure(figsize=(11, 4.5))
for k, (name, model) in enumerate(models.items()):
    ax = fig.add_subplot(1, 2, k + 1, projection="3d")
    cdesc = descs[name]
    q_nom = np.array(model.info.cooperative.arms[0].q_nominal)
    tips = []
    for placement, qi in zip(cdesc.arms, model.arm_configurations(q_nom)):
        R = np.array(placement.R.evalf(), dtype=float)
        o = np.array(placement.origin.evalf(), dtype=float).reshape(3, 1)
        pts = R @ np.asarray(points_f(qi), dtype=float) + o
        ax.plot(*pts, "o-", lw=3, label=f"arm {placement.name}")
        tips.append(pts[:, -1])
    tips = np.array(tips)
    ax.plot(*tips.T, "k-", lw=6, alpha=0.5, label="object")
    ax.set_title(name)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## The reduction
#
# Keep the first arm's joints $q$ as coordinates. Every other part of the chain is a function of
# them: the object's pose through the first arm's grasp, and each other arm's joints
# $q_i = \phi_i(q)$ (its tool point must stay on its contact), with $\dot q_i = W_i \dot q$,
# $W_i = \partial\phi_i/\partial q$. D'Alembert's principle on the constrained motion (virtual
# displacements $\delta q_i = W_i\,\delta q$) eliminates the contact forces and gives
# $X\ddot q + C_r\dot q + G_r = \sum_i W_i^T P_i$ with
# $X = H_1 + \sum_{i\ge2} W_i^T H_i W_i + J_o^T M_o J_o$ ($J_o$ maps $\dot q$ to the object's
# twist, $M_o$ its spatial inertia). The printed Eqs. 6-8 keep $H_1$ and the object only: the other
# arms' own dynamics are missing there.
#
# For `"paper"`, $\phi_b$ is the identity and the object translates with the tool point, so
# $W_b = I$ and $J_o = J$: the reduction is symbolic. The derived inertia matrix, in the parameters
# of the cooperative description (Eq. 33 corrected, with the factor 2):

# %%
X = tidy_matrix(paper.H, q)
equation("X(q)", X, q)
definitions = descs["paper"].parameterization.expressions
table(
    ["parameter", "as the description defines it"],
    [[f"${latex(s)}$", f"${latex(e)}$"] for s, e in zip(paper.pi, definitions)],
)

# %% [markdown]
# This is $X = 2H + m_o J^T J$, exactly: with one arm's $H$ at half the cooperative parameters
# (each of $\pi_1 \ldots \pi_8$ is twice one arm's) and $J$ the tool Jacobian,

# %%
pi = paper.pi
half = [p_ / 2 for p_ in pi[:8]]
J = arm.tool_jacobian
identity = 2 * arm.linear.H(half) + pi[11] * J.T * J
assert vanishes(paper.H - identity, q)
markdown(
    r"$X - (2H(\pi_{1..8}/2) + \pi_{12} J^T J) = 0$ identically (checked exactly), "
    r"where $\pi_{12} = m_o$."
)
m_o_J = tidy_matrix(pi[11] * J.T * J, q)
equation(r"m_o J^T J", m_o_J, q)

# %% [markdown]
# That is where Eq. 33's factor 2 comes from: the two arms move alike and each contributes its own
# $H$. The bar only translates, so its inertia tensor never enters: the regressor's columns of
# $\pi_9 = I_z$, $\pi_{10} = I_y$, $\pi_{11} = I_x$ are zero (the parameters stay, for the paper's
# numbering), while $m_o$ acts as a point mass at the tool point. Gravity, and the base parameters
# the regressor can identify:

# %%
equation("G_r(q)", tidy_matrix(paper.G, q), q, paper.gravity)
zero_cols = [k for k in range(len(pi)) if vanishes(paper.Y[:, k], q)]
markdown("zero columns of $Y_r$: " + ", ".join(f"${latex(pi[k])}$" for k in zero_cols))
assert [paper.param_names[k] for k in zero_cols] == ["pi9", "pi10", "pi11"]
markdown("base parameters: " + ", ".join(f"`{e}`" for e in paper.base.expressions(paper.param_names)))

# %% [markdown]
# $m_o$ is indistinguishable from extra mass at link 3's tip, so it folds into the arm's
# combinations ($m_o l_2^2$ into $\pi_2 + \pi_3$, and so on). The reduced Coriolis matrix is the
# Christoffel matrix of $X$, so $\dot X - 2C_r$ is skew, the property both control laws need:

# %%
X_dot = sum((paper.H.diff(qk) * qdk for qk, qdk in zip(q, qd)), sp.zeros(3, 3))
N = X_dot - 2 * paper.C
assert vanishes(N + N.T, q)
markdown(r"$(\dot X - 2C_r) + (\dot X - 2C_r)^T = 0$ identically (checked exactly).")

# %% [markdown]
# The torque of the reduced model is shared equally between the arms: the same joint torques
# $P_a = P_b = \tau/2$ keep both arms on the same motion, and a squeeze force along the contact
# line (which the grippers' friction needs to hold the bar) adds internal torques the reduced
# coordinates do not feel:

# %%
mp = models["paper"]
q0 = np.array(mp.info.cooperative.arms[0].q_nominal)
tau = np.array([0.4, 2.0, -0.3])
P = mp.distribute(q0, np.zeros(3), tau)
P_sq = mp.distribute(q0, np.zeros(3), tau, squeeze=mp.info.cooperative.friction.squeeze_to_hold_N)
table(
    ["", "arm a (N m)", "arm b (N m)"],
    [
        ["tau = " + str(tau.tolist()), np.round(P[0], 4).tolist(), np.round(P[1], 4).tolist()],
        [
            f"with squeeze {mp.info.cooperative.friction.squeeze_to_hold_N:.3g} N",
            np.round(P_sq[0], 4).tolist(),
            np.round(P_sq[1], 4).tolist(),
        ],
    ],
)
W_paper = mp.backend.call("constraint_map", q0)
assert np.allclose(W_paper, np.vstack([np.eye(3), np.eye(3)]))
assert np.allclose(P_sq[0] + P_sq[1], tau) and np.allclose(P[0], tau / 2)

# %% [markdown]
# ## The facing layout: a constraint map by inverse kinematics
#
# In `"facing"` arm A holds the object rigidly: the object's frame is A's last link frame times a
# fixed offset, so it turns with A's link 3, whose angular velocity is

# %%
equation(r"\omega_o = J_{\omega,3}(q)\,\dot q,\quad J_{\omega,3}", tidy_matrix(kin.angular_jacobian(2), q), q)

# %% [markdown]
# Arm B must keep its tool point on the object's point $c_B(q)$, a function of A's joints. Its joints
# $q_B = \phi_B(q)$ solve $p_B(q_B) = c_B(q)$, which has no closed form worth writing; the derivation
# builds $\phi_B$ in CasADi from B's own generated kinematics (Newton steps from a first-order
# predictor), and by the implicit function theorem
# $W_B = J_B(q_B)^{-1}\,\partial c_B/\partial q$. At the nominal pose:

# %%
mf = models["facing"]
qf = np.array(mf.info.cooperative.arms[0].q_nominal)
qA, qB = mf.arm_configurations(qf)
W = mf.backend.call("constraint_map", qf)
WA, WB = W[:3], W[3:]
markdown(f"$q_A$ = {np.round(qA, 6).tolist()}, $q_B = \\phi_B(q_A)$ = {np.round(qB, 6).tolist()}")
equation(r"W_B(q_A)", sp.Matrix(np.round(WB, 5)))
h = 1e-6
follower = [mf.arm_configurations(qf + h * e)[1] - mf.arm_configurations(qf - h * e)[1] for e in np.eye(3)]
W_fd = np.column_stack(follower) / (2 * h)
markdown(f"finite differences of $\\phi_B$ agree with $W_B$ to {np.max(np.abs(W_fd - WB)):.1e}")
assert np.max(np.abs(W_fd - WB)) < 1e-7
assert np.allclose(WA, np.eye(3))

# %% [markdown]
# The reduced inertia is then $X = H_A + W_B^T H_B W_B + (\text{object})$ with each arm's own
# $H$: the single arm's generated function, evaluated at each arm's joints, gives it back exactly
# when the object's parameters are set to zero, and the object's share is what remains:

# %%
m_arm = coopgen.load_model("paper-arm")
pf = mf.param_sets["table2"].copy()
no_object = pf.copy()
no_object[8:] = 0.0
rng = np.random.default_rng(5)
worst = 0.0
for _ in range(20):
    qs = qf + rng.uniform(-0.2, 0.2, 3)
    qa_, qb_ = mf.arm_configurations(qs)
    Wb = mf.backend.call("constraint_map", qs)[3:]
    arms_only = m_arm.H(qa_, pf[:8]) + Wb.T @ m_arm.H(qb_, pf[:8]) @ Wb
    worst = max(worst, float(np.max(np.abs(mf.H(qs, no_object) - arms_only))))
obj_share = mf.H(qf, pf) - mf.H(qf, no_object)
eig = np.linalg.eigvalsh(obj_share)
markdown(
    f"max over 20 states of $|X_{{\\pi_o = 0}} - (H_A + W_B^T H_B W_B)|$ = {worst:.1e}; "
    f"the object's share at the nominal pose has eigenvalues {np.round(eig, 5).tolist()}"
)
assert worst < 1e-12
assert np.min(eig) > -1e-12
zero_cols_f = [
    mf.param_names[k]
    for k in range(mf.n_params)
    if np.allclose(
        [mf.Y(qf + rng.uniform(-0.2, 0.2, 3), *rng.uniform(-1, 1, (3, 3)))[:, k] for _ in range(5)], 0
    )
]
markdown(
    f"zero columns of facing's $Y_r$: {zero_cols_f or 'none'}; the object's inertia matters here. "
    "Base parameters: " + ", ".join(f"`{e}`" for e in mf.base_parameters)
)
assert zero_cols_f == []

# %% [markdown]
# The torque split for `"facing"` is the minimum-norm one among all $(P_A, P_B)$ with
# $W_A^T P_A + W_B^T P_B = \tau$:

# %%
PA, PB = mf.distribute(qf, np.zeros(3), tau)
table(
    ["tau (N m)", "arm A (N m)", "arm B (N m)"],
    [[str(tau.tolist()), np.round(PA, 4).tolist(), np.round(PB, 4).tolist()]],
)
assert np.allclose(WA.T @ PA + WB.T @ PB, tau)

# %% [markdown]
# ## The generated code says the same
#
# `coopgen.load_model("paper")` must return the symbolic $X$, $C_r$, $G_r$ and $Y_r$ shown above, and
# both systems' $X$ must be symmetric positive definite with $\dot X - 2C_r$ skew (for "facing",
# $\dot X$ by central differences along $\dot q$) at random states of the closed chain.

# %%
args = [*q, *qd, *v, *a, *pi]
f_X, f_C, f_G, f_Y = (sp.lambdify(args, M_, "numpy") for M_ in (paper.H, paper.C, paper.G, paper.Y))
worst = 0.0
for _ in range(30):
    xq, xqd, xv, xa = (rng.uniform(-np.pi, np.pi, 3) for _ in range(4))
    xpi = rng.uniform(0.1, 2.0, len(pi))
    x = [*xq, *xqd, *xv, *xa, *xpi]
    for got, want in [
        (mp.H(xq, xpi), f_X(*x)),
        (mp.C(xq, xqd, xpi), f_C(*x)),
        (mp.G(xq, xpi), np.ravel(f_G(*x))),
        (mp.Y(xq, xqd, xv, xa), f_Y(*x)),
    ]:
        worst = max(worst, float(np.max(np.abs(got - want))))
print(f"paper: generated vs symbolic, largest difference {worst:.1e}")
assert worst < 1e-10
skew = 0.0
for model, centre, spread in ((mp, q0, 1.0), (mf, qf, 0.2)):
    for _ in range(20):
        xq = centre + rng.uniform(-spread, spread, 3)
        xqd = rng.uniform(-1, 1, 3)
        Xq = model.H(xq, pf if model is mf else None)
        assert np.allclose(Xq, Xq.T, atol=1e-12) and np.min(np.linalg.eigvalsh(Xq)) > 0
        h = 1e-6
        Xd = (model.H(xq + h * xqd) - model.H(xq - h * xqd)) / (2 * h)
        Nn = Xd - 2 * model.C(xq, xqd)
        skew = max(skew, float(np.max(np.abs(Nn + Nn.T))))
print(f"both systems: X symmetric positive definite; largest |N + N^T| = {skew:.1e}")
assert skew < 1e-6
print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")
