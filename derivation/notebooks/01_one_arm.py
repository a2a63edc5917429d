# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 1. One arm: from its description to H, C, G and the regressor
#
# This notebook follows one of the paper's two identical 3-DoF arms from its description file
# `derivation/models/paper-arm.toml` to the equations of motion
#
# the joint-space inertia matrix, the Christoffel-form Coriolis matrix, gravity, the Slotine-Li
# regressor linear in the paper's parameter vector, which combinations of those parameters can be
# identified at all, and the numbers of the paper's Table II. Every formula below is the LaTeX of
# an object the pipeline (`derivation/`) computes; the only work done here is an exact rewrite into
# the paper's abbreviations $c_2 = \cos q_2$, $s_{23} = \sin(q_2 + q_3)$, which the helper checks
# numerically before it shows anything. The last cell ties it all to the generated code that
# `coopgen.load_model("paper-arm")` serves.

# %%
import time

import numpy as np
import sympy as sp
from coopgen_derive.derive.dynamics import (
    christoffel_matrix,
    spatial_inertia,
    standard_dynamics,
    standard_values,
)
from coopgen_derive.derive.kinematics import chain_kinematics
from coopgen_derive.derive.system import derive_arm
from coopgen_derive.describe.arm import load_arm
from coopgen_derive.notebooks.render import equation, latex, markdown, table, tidy, tidy_matrix, vanishes
from coopgen_derive.paper import printed

import coopgen

SOURCE = "derivation/models/paper-arm.toml"
t_start = time.perf_counter()
desc = load_arm(SOURCE)
arm = derive_arm(desc, lagrangian=True)
q, qd, v, a = arm.q, arm.qd, arm.v, arm.a
g = arm.gravity
print(
    f"{desc.title}: {desc.n} joints, {len(arm.pi)} parameters, derived in "
    f"{time.perf_counter() - t_start:.1f} s"
)

# %% [markdown]
# ## The description
#
# A description lists the links from the base outwards. Each link is moved by one revolute joint
# whose origin (in the parent link's frame) and axis are given, and carries a mass, a centre of mass
# and an inertia tensor about that centre, in the link's own frame. Lengths and masses are *named
# quantities*, kept as symbols through the derivation so that the paper's parameters (products such
# as $m_3 l_2^2$) can be recognised in the result; their values are substituted only at the end.

# %%
table(["quantity", "value"], [(str(k), float(val)) for k, val in desc.quantities.items()])
table(
    ["link", "joint origin", "joint axis", "mass", "CoM", "inertia about CoM (xx, yy, zz)"],
    [
        (
            ln.name,
            f"${latex(sp.Matrix(ln.joint_origin).T)}$",
            ln.joint_axis,
            f"${latex(ln.mass)}$",
            f"${latex(sp.Matrix(ln.com).T)}$",
            f"${latex(sp.Matrix([ln.inertia[k] for k in ('xx', 'yy', 'zz')]).T)}$",
        )
        for ln in desc.links
    ],
)

# %% [markdown]
# Links 2 and 3 are slender rods along their local $x$ axis (no inertia about it), their centres of
# mass at mid-length. Joint 1 turns about the vertical; joints 2 and 3 turn about $-y$, so that a
# positive angle lifts the link (the only reading consistent with the paper's printed $G$).
#
# ## Kinematics
#
# The chain is composed frame by frame: $R_i = R_{i-1} R_{\text{axis}_i}(q_i)$ and
# $o_i = o_{i-1} + R_{i-1}\,\text{origin}_i$. The tool point is the tip of link 3:

# %%
kin = chain_kinematics(desc)
p = tidy_matrix(kin.tool_position, q)
Jt = tidy_matrix(kin.tool_jacobian, q)
equation(r"p(q)", p, q)
equation(r"J(q) = \frac{\partial p}{\partial q}", Jt, q)
det_J = sp.factor(sp.trigsimp(tidy(kin.tool_jacobian.det(), q)))
equation(r"\det J", det_J, q)
assert vanishes(det_J - kin.tool_jacobian.det(), q)

# %% [markdown]
# The determinant vanishes when the arm is stretched or folded ($s_3 = 0$) and when the tool point
# is on the vertical axis of joint 1 ($l_2 c_2 + l_3 c_{23} = 0$): those are the singular poses the
# trajectory generator must avoid.
#
# ## Kinetic energy
#
# Link $i$'s frame origin moves with $v_i = J_{o,i}\dot q$ and the link turns with
# $\omega_i = J_{\omega,i}\dot q$. Written in the link's frame, its kinetic energy is
# $T_i = \tfrac12 [v_i; \omega_i]^T M_i [v_i; \omega_i]$ with $M_i$ the spatial inertia about the
# frame origin, built from the ten standard parameters (mass, first moments, inertia about the
# origin by the parallel-axis theorem). For the paper's arm:

# %%
dyn = standard_dynamics(kin, g)
values = standard_values(desc)
to_physical = {s: val for ps, vs in zip(dyn.params, values) for s, val in zip(ps, vs)}
qdot = sp.Matrix(qd)
T_links = []
for i in range(desc.n):
    body = kin.body_jacobian(i) * qdot  # [v_i; w_i] in link i's frame
    Ti = (body.T * spatial_inertia(values[i]) * body)[0, 0] / 2
    T_links.append(tidy(Ti, q))
    equation(f"T_{i + 1}", T_links[-1], q)

# %% [markdown]
# Link 1 only spins about its own axis ($I_d$ acts, its mass $m_1$ never moves); link 2 is a rod
# turning about its end; link 3 is a rod whose end (the elbow) moves, hence the $l_2$ terms.
# Collecting $T = \sum_i T_i = \tfrac12 \dot q^T H(q) \dot q$ gives the inertia matrix, in the
# physical quantities:

# %%
H_phys = tidy_matrix(dyn.H.xreplace(to_physical), q)
equation("H(q)", H_phys, q)
T_total = sum(T_links, sp.S.Zero)
assert vanishes(T_total - (qdot.T * H_phys * qdot)[0, 0] / 2, q)
print("sum of the links' kinetic energies == 1/2 qd^T H qd: exactly")

# %% [markdown]
# ## Potential energy and gravity
#
# With $g$ along $-z$, $V = g \sum_i m_i z_{c,i}(q)$ and $G = \partial V / \partial q$:

# %%
V_phys = tidy(dyn.potential.xreplace(to_physical), q)
equation("V(q)", V_phys, q, g)
G_phys = tidy_matrix(dyn.G.xreplace(to_physical), q)
equation(r"G(q) = \left(\frac{\partial V}{\partial q}\right)^T", G_phys, q, g)

# %% [markdown]
# The constant terms of $V$ (link 1's height, the shoulder height $d_1$) drop out of $G$; joint 1
# feels no gravity because it turns about the vertical.
#
# ## The paper's parameters (Eq. 33, corrected)
#
# $H$ and $G$ are linear in products of the quantities. The description names those products,
# the paper's $\pi_1 \ldots \pi_8$ for one arm (the printed Eq. 33 carries a factor 2 because it
# counts two arms; the cooperative notebook shows where that factor comes from):

# %%
params = desc.parameterization
for sym, expr in zip(arm.pi, params.expressions):
    equation(latex(sym), expr)

# %% [markdown]
# The derivation matches the dynamics to these products monomial by monomial, exactly; a term that
# no parameter covers would be an error. The printed Eq. 33 (from `derivation/printed.py`, the
# paper's formulas as printed) gives, for two arms,

# %%
equation(r"\pi_4^{\text{printed}}", printed.EQ33[3])

# %% [markdown]
# The derivation says which product really multiplies $c_3$ in $H_{23}$, the coupling between the
# two elevation joints:

# %%
H23 = sp.expand(H_phys[1, 2])
coupling = H23.coeff(sp.cos(q[2]))
equation(r"H_{23}", H23, q)
equation(r"\text{coefficient of } c_3 \text{ in } H_{23}", coupling)
assert sp.expand(coupling - params.expressions[3]) == 0

# %% [markdown]
# It is $m_3 l_2 l_{c3}$: link 3's mass times the distance from joint 2 to the elbow times the
# distance from the elbow to link 3's centre of mass. The printed form is not even an inertia
# (kg m$^3$, and the arm has no length $l_1$); the errata notebook lists it with the other printed
# errors.
#
# In these parameters the inertia matrix and gravity are

# %%
equation(r"H(q) = \sum_k \pi_k H_k(q)", tidy_matrix(arm.H, q), q)
equation(r"G(q) = \sum_k \pi_k G_k(q)", tidy_matrix(arm.G, q), q, g)

# %% [markdown]
# ## Coriolis and centrifugal terms: the Christoffel matrix
#
# The Euler-Lagrange equations $\frac{d}{dt}\frac{\partial L}{\partial \dot q} -
# \frac{\partial L}{\partial q} = \tau$ with $L = T - V$ give $H\ddot q + C\dot q + G = \tau$ for
# many matrices $C$; the pipeline takes the one built from the Christoffel symbols of the first
# kind. Here is its definition, produced by the pipeline's own `christoffel_matrix` applied to a
# general symmetric $2\times 2$ inertia matrix:

# %%
x1, x2, y1, y2 = sp.symbols("q1 q2 qd1 qd2", real=True)
h = sp.Matrix(2, 2, lambda i, j: sp.Function(f"h_{{{min(i, j) + 1}{max(i, j) + 1}}}")(x1, x2))
equation(r"C_{\text{general}}", christoffel_matrix(h, [x1, x2], [y1, y2]))

# %% [markdown]
# that is, $C_{ij} = \sum_k \tfrac12 (\partial_k H_{ij} + \partial_j H_{ik} - \partial_i H_{jk})
# \dot q_k$. For the paper's arm:

# %%
C = tidy_matrix(arm.C, q)
equation(r"C(q, \dot q)", C, q)

# %% [markdown]
# First check: these really are the Euler-Lagrange equations. The pipeline never forms $L$; here
# we do, differentiate it, and compare with $H\ddot q + C\dot q + G$ (in the physical quantities):

# %%
qdd = sp.symbols("qdd1:4", real=True)
L = T_total - V_phys
dL_dqd = [sp.diff(L, x) for x in qd]
ddt = [
    sum(sp.diff(f, qk) * qdk for qk, qdk in zip(q, qd)) + sum(sp.diff(f, x) * xdd for x, xdd in zip(qd, qdd))
    for f in dL_dqd
]
lagrange = sp.Matrix([ddt[i] - sp.diff(L, q[i]) for i in range(desc.n)])
C_phys = christoffel_matrix(H_phys, q, qd)
model_form = H_phys * sp.Matrix(qdd) + C_phys * qdot + G_phys
assert vanishes(lagrange - model_form, q)
print("d/dt dL/dqd - dL/dq == H qdd + C qd + G: exactly")

# %% [markdown]
# Second check, the property every Lyapunov argument of the paper rests on (Eq. 19): with this
# $C$, $N = \dot H - 2C$ is skew-symmetric, so $\sigma^T N \sigma = 0$ for every $\sigma$:

# %%
H_dot = sum((arm.H.diff(qk) * qdk for qk, qdk in zip(q, qd)), sp.zeros(desc.n, desc.n))
N = tidy_matrix(H_dot - 2 * arm.C, q)
equation(r"N = \dot H - 2C", N, q)
assert vanishes(N + N.T, q)
print("N + N^T == 0: exactly")

# %% [markdown]
# ## The regressor
#
# Because $H$, $C$ and $G$ are linear in $\pi$, so is $H a + C(q, \dot q) v + G$ for any vectors
# $v$, $a$: it equals $Y(q, \dot q, v, a)\,\pi$. With $v = \dot q$, $a = \ddot q$ it is the
# inverse dynamics; the adaptive and robust laws use $v = v_0$, $a = a_0$ (Eqs. 11-13). The pipeline
# builds column $k$ as $H_k a + C(H_k) v + G_k$. The columns of the paper's arm:

# %%
Y = tidy_matrix(arm.Y, q)
for k, sym in enumerate(arm.pi):
    equation(f"Y_{{:,{k + 1}}} \\;({latex(sym)})", Y[:, k], q, g)

# %%
assert vanishes(arm.Y * sp.Matrix(arm.pi) - (arm.H * sp.Matrix(a) + arm.C * sp.Matrix(v) + arm.G), q)
print("Y pi == H a + C v + G: exactly")

# %% [markdown]
# ## Base parameters: what the regressor can identify
#
# Two pairs of columns are identical, symbolically:

# %%
names = arm.param_names
pairs = [(i, j) for i in range(len(names)) for j in range(i + 1, len(names)) if Y[:, i] == Y[:, j]]
for i, j in pairs:
    markdown(f"- column of ${latex(arm.pi[i])}$ = column of ${latex(arm.pi[j])}$")
assert pairs == [(1, 2), (5, 6)]

# %% [markdown]
# Physically: $m_3 l_2^2$ is link 3's mass seen as a point at the elbow, which to the arm is
# indistinguishable from more inertia of link 2 about joint 2; likewise $m_3 l_2$ is that point
# mass's gravity moment, indistinguishable from link 2's own $m_2 l_{c2}$. Motion alone can
# therefore only reveal $\pi_2 + \pi_3$ and $\pi_6 + \pi_7$. The pipeline finds this numerically
# (Gautier's method: stack $Y$ at random states, keep the columns that raise the rank), which also
# works where no symbolic comparison is feasible:

# %%
base = arm.base
base_expr = base.expressions(names)
markdown(
    f"rank {len(base.independent)} of {len(names)}; base parameters: "
    + ", ".join(f"`{e}`" for e in base_expr)
)
assert base_expr == ["pi1", "pi2 + pi3", "pi4", "pi5", "pi6 + pi7", "pi8"]

# %% [markdown]
# This is why no test may expect the adaptive law's individual estimates $\hat\pi_2$, $\hat\pi_3$
# to converge to the true values: only their sum is determined by the motion.
#
# ## Table II recomputed from Table I
#
# Evaluating the corrected Eq. 33 at the description's quantities (Table I, completed with rod
# inertias $I_2 = m_2 l_2^2/12$, $I_3 = m_3 l_3^2/12$) gives the first eight entries of the
# paper's Table II, which the description also stores as printed (`param_sets.table2`):

# %%
quantity = {str(k): k for k in desc.quantities}
recomputed = [float(e.subs(desc.quantities)) for e in params.expressions]
printed2 = desc.param_sets["table2"]
table(
    ["", *names],
    [
        ["Eq. 33 at Table I", *recomputed],
        ["Table II as printed", *printed2],
    ],
)
assert np.allclose(recomputed, printed2, rtol=0, atol=1e-12)
assert printed2 == [float(x) for x in printed.TABLE2[:8]]  # the description holds the paper's digits

# %% [markdown]
# Table II is therefore Eq. 33 *without* the factor 2. Table III ($\pi_0$, the upper bounds) follows
# the same way from the mass increments of Section VII (Eq. 32, the upper bounds of
# $\Delta m_2$ and $\Delta m_3$), with the rod inertias growing with the mass; Table IV ($\rho$) is their
# difference except $\rho_1$, which the paper sets to 0.01 where the difference is 0 ($I_d$ has no
# uncertainty):

# %%
m2, m3, I2, I3 = (quantity[n] for n in ("m2", "m3", "I2", "I3"))
bounds = printed.MASS_BOUNDS
markdown("Eq. 31-32 as printed: " + ", ".join(f"$\\Delta {k}$ up to {v} kg" for k, v in bounds.items()))
heavier = dict(desc.quantities)
heavier[m2] = desc.quantities[m2] + sp.Rational(bounds["m2"])
heavier[m3] = desc.quantities[m3] + sp.Rational(bounds["m3"])
heavier[I2] = desc.quantities[I2] * heavier[m2] / desc.quantities[m2]
heavier[I3] = desc.quantities[I3] * heavier[m3] / desc.quantities[m3]
upper = [float(e.subs(heavier)) for e in params.expressions]
rho = [u - lo for u, lo in zip(upper, recomputed)]
table(
    ["", *names],
    [
        ["Eq. 33, masses + Eq. 32", *upper],
        ["Table III as printed", *desc.param_sets["table3"]],
        ["difference III - II", *rho],
        ["Table IV as printed", *desc.param_sets["table4"]],
    ],
)
assert np.allclose(upper, desc.param_sets["table3"], rtol=0, atol=1e-12)
differs = [names[k] for k in range(len(names)) if abs(rho[k] - desc.param_sets["table4"][k]) > 1e-12]
assert differs == ["pi1"]
markdown(f"Table IV differs from III - II only at {', '.join(differs)}.")

# %% [markdown]
# ## The generated code says the same
#
# `make generate` turned exactly these objects into CasADi functions (after common-subexpression
# elimination, without any simplification). At random states the runtime's functions must agree
# with the symbolic matrices shown above, for a random parameter vector, and its metadata must carry
# the same parameters, parameter sets and base parameters.

# %%
model = coopgen.load_model("paper-arm")
rng = np.random.default_rng(2024)
args = [*q, *qd, *v, *a, *arm.pi]
f_H, f_C, f_G, f_Y = (sp.lambdify(args, M, "numpy") for M in (arm.H, arm.C, arm.G, arm.Y))
f_p, f_J = (sp.lambdify(q, M.subs(desc.quantities), "numpy") for M in (kin.tool_position, kin.tool_jacobian))
worst = 0.0
for _ in range(50):
    xq, xqd, xv, xa = (rng.uniform(-np.pi, np.pi, 3) for _ in range(4))
    xpi = rng.uniform(0.1, 2.0, len(arm.pi))
    x = [*xq, *xqd, *xv, *xa, *xpi]
    H_, C_, G_ = f_H(*x), f_C(*x), np.ravel(f_G(*x))
    compared = [
        (model.H(xq, xpi), H_),
        (model.C(xq, xqd, xpi), C_),
        (model.G(xq, xpi), G_),
        (model.Y(xq, xqd, xv, xa), f_Y(*x)),
        (model.inverse_dynamics(xq, xqd, xa, xpi), H_ @ xa + C_ @ xqd + G_),
        (model.tool_position(xq), np.ravel(f_p(*xq))),
        (model.tool_point_jacobian(xq), f_J(*xq)),
    ]
    for got, want in compared:
        worst = max(worst, float(np.max(np.abs(np.asarray(got) - np.asarray(want)))))
print(f"largest difference, generated vs symbolic (H, C, G, Y, inverse dynamics, p, J): {worst:.2e}")
assert worst < 1e-10
assert model.param_names == names
assert np.allclose(model.param_sets["table2"], recomputed)
assert model.base_parameters == base_expr
print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")
