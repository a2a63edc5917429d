# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 6. Real arms carrying one object: the model in object space
#
# The paper reduces two 3-DoF arms and their object to the joints of the first arm (notebook 2).
# Six- and seven-joint arms can hold an object rigidly in both hands, as real dual-arm cells carry
# a box; then the natural coordinates are the object's own pose. This notebook shows the
# object-space model the pipeline derives for such a cell (`derivation/derive/object_space.py`),
# checks its properties on the two shipped cells (two UR5s, two Pandas, read from
# example-robot-data), and shows that for the paper's arms and grasps it is the paper's Eq. 6,
# corrected, in other coordinates.

# %%
import time
from pathlib import Path

import numpy as np
from coopgen_derive.generate import generate
from coopgen_derive.notebooks.render import markdown, table

import coopgen
from coopgen.objectspace import scenario
from coopgen.objectspace.simulate import simulate_cell

t_start = time.perf_counter()
CELLS = Path("derivation/models/cells")
OUT = Path("build/cells")  # derived on first use; generation's index keeps it up to date
timings = generate(OUT, [CELLS / "two-ur5.toml", CELLS / "two-panda.toml"], log=lambda line: None)
ur5, panda = (coopgen.load_model(OUT / name) for name in ("two-ur5", "two-panda"))
print(f"cells ready in {time.perf_counter() - t_start:.1f} s (derived now: {sorted(timings) or 'none'})")

# %% [markdown]
# ## Coordinates
#
# The configuration is $x = (p_o, \mathrm{quat}_o, s)$: the object frame's origin in the world, its
# orientation as a unit quaternion $(x, y, z, w)$, and the *posture* joints $s$ (below). The
# velocity is $\xi = (v_o, \omega_o, \dot s)$ with the object's twist in **world axes**, $v_o$ the
# velocity of its frame's origin: the convention of the arms' tool Jacobians and of Pinocchio's
# `LOCAL_WORLD_ALIGNED`, and the one in which the orientation error below is simplest.
#
# Arm $i$ holds the object at its grasp: its tool frame sits at $a_i$ in the object frame, turned
# by $R_{g,i}$. With $r_i = R_o a_i$ the tool frame moves with the twist
# $A_i \xi_o$, $A_i = \begin{pmatrix} I & -[r_i]_\times \\ 0 & I \end{pmatrix}$ (only the top rows
# for a point contact), so $J_i \dot q_i = A_i \xi_o$. A 6-joint arm with a rigid grasp has its
# joints fixed by the object's pose (locally: inverse kinematics, a Newton program in CasADi SX
# that serialises and prints to C). A 7-joint arm has one joint more than its grasp fixes: one of
# its joints (the Panda's joint 3, the elbow's swing) becomes a coordinate of the cell. With
# $K_i = \begin{pmatrix} J_i \\ E_i \end{pmatrix}$ ($E_i$ picks the posture joint),
#
# $$\dot q_i = W_i \xi, \qquad W_i = K_i^{-1} \begin{pmatrix} A_i & 0 \\ 0 & S_i \end{pmatrix},$$
#
# whose part $K_i^{-1} (0; \dot s)$ lies in the null space of $J_i$: the joint rates split into the
# part that moves the grasp and a null-space part whose coordinate is a joint angle. (The
# pseudo-inverse's null-space velocity is not the rate of any coordinate; the Christoffel property
# below needs coordinates.)
#
# ## The model
#
# D'Alembert's principle on the closed chain (arm $i$ feels $-f_i$ from the object) gives
#
# $$\Lambda(x)\,\dot\xi + \mu(x, \xi)\,\xi + g(x) = F = \sum_i W_i^T \tau_i,$$
#
# $$\Lambda = M_o + \sum_i W_i^T H_i W_i, \quad \mu = \mu_o + \sum_i W_i^T (H_i \dot W_i + C_i W_i),
# \quad g = g_o + \sum_i W_i^T G_i,$$
#
# with each arm's $H_i, C_i, G_i$ from its recursive forms (notebook 1) and the object's
# $M_o = X M_b X^T$, $\mu_o = X C_b X^T - M_o [\omega]^\wedge$ ($X = \mathrm{diag}(R_o, R_o)$,
# $C_b u = u \times^* (M_b \xi_b)$, skew). For 6-joint arms $W_i = J_i^{-1} A_i$ and
# $\Lambda = M_o + \sum_i A_i^T J_i^{-T} H_i J_i^{-1} A_i$. Everything is linear in the stacked
# parameters (arm 1's ten per body, arm 2's, the object's ten), and
# $Y_o(x, \xi, v, a) = Y_{obj} + \sum_i W_i^T Y_i(q_i, W_i \xi, W_i v, W_i a + \dot W_i v)$.

# %%
rows = []
for m in (ur5, panda):
    c_lines = sum(1 for _ in (m.folder / m.info.c.source).open())
    rows.append([m.name, m.n, m.nx, m.m, m.n_params, len(m.base_parameters), c_lines])
table(["cell", "n (velocity)", "nx (configuration)", "arm joints", "parameters", "base parameters",
       "lines of C"], rows)  # fmt: skip

# %% [markdown]
# ## Its properties, at random states of each cell
#
# $\Lambda$ symmetric positive definite; $\dot\Lambda - 2\mu$ skew, with $\dot\Lambda$ the derivative
# of the generated $\Lambda(x)$ along $\dot x$ (by central differences here; the tests differentiate
# the CasADi graph exactly); $Y_o \pi = \Lambda a + \mu v + g$.

# %%
rng = np.random.default_rng(0)
worst = {"skew": 0.0, "Y": 0.0}
for m in (ur5, panda):
    for _ in range(10):
        x = m.x_nominal + np.r_[rng.uniform(-0.05, 0.05, 3), np.zeros(4), rng.uniform(-0.2, 0.2, m.n - 6)]
        xi, v, a = (rng.normal(0, 0.5, m.n) for _ in range(3))
        L = m.Lambda(x)
        assert np.allclose(L, L.T, atol=1e-12) and np.linalg.eigvalsh(L).min() > 0
        h = 1e-6
        Ldot = (m.Lambda(x + h * m.pose_rate(x, xi)) - m.Lambda(x - h * m.pose_rate(x, xi))) / (2 * h)
        N = Ldot - 2 * m.mu(x, xi)
        worst["skew"] = max(worst["skew"], float(np.abs(N + N.T).max() / np.abs(N).max()))
        rhs = L @ a + m.mu(x, xi) @ v + m.g(x)
        worst["Y"] = max(worst["Y"], float(np.abs(m.Y(x, xi, v, a) @ m.param_sets["nominal"] - rhs).max()))
print(f"largest |N + N^T| / |N| = {worst['skew']:.1e}")
print(f"largest |Y pi - (Lambda a + mu v + g)| = {worst['Y']:.1e}")

# %% [markdown]
# ## The paper's Eq. 6 is this model for the paper's arms and grasps
#
# The paper's arms hold the object through point contacts and the object only translates
# ("paper", notebook 2): its coordinates are then $x = p_o$, and each arm's $J_i$ is its 3 x 3 tool
# point Jacobian, so $W_i = J_i^{-1}$ and $\Lambda_p = m_o I + \sum_i J_i^{-T} H_i J_i^{-1}$. With both
# arms moving alike, $\dot x = J \dot q$: pulled back to the first arm's joints,
# $J^T \Lambda_p J = 2H + m_o J^T J$, which is the paper's corrected $X$ (and the same holds for the
# velocity and gravity terms: $J^T(\Lambda_p \ddot x + \mu_p \dot x + g_p)$ is the reduced inverse
# dynamics). The printed Eq. 6, $X = H_1 + J_1^T B_1^{-1} C$, keeps $H_1$ and the object
# ($J^T M_o J$, the term $J_1^T B_1^{-1} C$): it is $J^T \Lambda_p J$ without the second arm's
# $J^T J_2^{-T} H_2 J_2^{-1} J = H_2$, the error paper-notes records. The check below uses the
# shipped "paper-arm" and "paper" systems.

# %%
arm, paper = coopgen.load_model("paper-arm"), coopgen.load_model("paper")
m_o = paper.param_sets["nominal"][paper.param_names.index(paper.info.cooperative.object_mass_parameter)]
g = paper.gravity
worst_X = worst_tau = worst_printed = 0.0
for _ in range(20):
    q = paper.q_nominal + rng.uniform(-0.3, 0.3, 3)
    qd, qdd = rng.normal(0, 1, 3), rng.normal(0, 1, 3)
    J, H = arm.tool_point_jacobian(q), arm.H(q)
    Ji = np.linalg.inv(J)
    Lam_p = m_o * np.eye(3) + 2 * Ji.T @ H @ Ji  # two arms, each at q
    worst_X = max(worst_X, float(np.abs(J.T @ Lam_p @ J - paper.H(q)).max()))
    xd, jdq = J @ qd, arm.tool_point_jdot_qd(q, qd)
    xdd = J @ qdd + jdq
    mu_xd = 2 * Ji.T @ (arm.C(q, qd) @ qd - H @ Ji @ jdq)  # mu_p xdot: each arm's H Wdot + C W
    g_p = m_o * g * np.array([0.0, 0.0, 1.0]) + 2 * Ji.T @ arm.G(q)
    tau = J.T @ (Lam_p @ xdd + mu_xd + g_p)
    worst_tau = max(worst_tau, float(np.abs(tau - paper.inverse_dynamics(q, qd, qdd)).max()))
    printed = H + m_o * J.T @ J  # the printed Eq. 6: the second arm's inertia is missing
    worst_printed = max(worst_printed, float(np.abs(J.T @ Lam_p @ J - printed - H).max()))
print(f"|J^T Lambda_p J - X| = {worst_X:.1e}")
print(f"|J^T (Lambda_p x'' + mu_p x' + g_p) - tau_paper| = {worst_tau:.1e}")
print(f"J^T Lambda_p J - (printed X) - H_2 = {worst_printed:.1e}")

# %% [markdown]
# ## The wrench split and the internal wrench
#
# A generalized force $F$ moves the cell by $\dot\xi = \Lambda^{-1}(F - \mu\xi - g)$. The object then
# needs the wrench $w_o = M_o \dot\xi_o + \mu_o \xi_o + g_o$, shared by the grasps with the
# minimum-norm $f = G^+ w_o$, $G = [A_1^T\ A_2^T]$, plus an internal wrench that does not move it:
# $y$, the wrench arm 1 applies about the object's origin against arm 2 (object axes). Each arm's
# torque is what carries it along and applies its share, $\tau_i = H_i \ddot q_i + C_i \dot q_i + G_i +
# J_i^T f_i$, and $\sum_i W_i^T \tau_i = F$ for any $y$. Holding the Pandas' box still and squeezing
# it with 20 N:

# %%
x = panda.x_nominal
F = panda.g(x)
tau, wrenches = panda.split_wrenches(x, np.zeros(panda.n), F, scenario.INTERNAL)
table(
    ["arm", "joint torques (N m)", "grasp wrench on the box (N; N m, world)"],
    [
        [name, np.round(t, 3).tolist(), np.round(w, 3).tolist()]
        for name, t, w in zip(panda.arm_names, tau, wrenches)
    ],
)
W = np.vstack(panda.arm_maps(x))
assert np.allclose(W.T @ np.concatenate(tau), F, atol=1e-9)
assert np.allclose(panda.internal_wrench(x, np.concatenate(wrenches)), scenario.INTERNAL, atol=1e-9)

# %% [markdown]
# ## Control in object space
#
# The laws (adaptive, robust, computed torque; notebook 4) are functions of the regressor and of
# $\sigma$ only, so `coopgen.objectspace.ObjectSpace` runs each of them on the object: it supplies
# the errors $e = (p_d - p,\ e_R,\ s_d - s)$ with the world-frame orientation error
# $e_R = \tfrac12 \mathrm{vee}(R_d R^T - R R_d^T)$ and its exact rate, and the Lyapunov function's
# orientation term $c\,\mathrm{tr}(I - R_d R^T)$, whose rate is $2c\, e_R \cdot (\omega_d - \omega)$: with
# $\sigma = v_0 - \xi$ the adaptive law's $V$ is non-increasing as in Eq. 22. A short run of the
# scenario on the two UR5s (`coopgen demo two-arms` runs it in full, also on MuJoCo;
# `coopgen simulate --system two-ur5` runs one law from the cell's scenario file, and on a model
# loaded with `backend="c"` each run is one call of the cell's whole-run C,
# `two_ur5_object_simulate_<law>`):

# %%
from coopgen.objectspace.reference import lift_turn_set_down  # noqa: E402

path = lift_turn_set_down(ur5.x_nominal[:3], times=(0.8, 1.0, 0.8))
runs = {
    name: simulate_cell(ur5, path, ctrl, duration=3.0) for name, ctrl in scenario.controllers(ur5).items()
}
table(
    ["law", "max position error (mm)", "max orientation error (deg)", "max joint torque (N m)"],
    [[k, r.metrics()["max_position_error_mm"], r.metrics()["max_orientation_error_deg"],
      r.metrics()["max_joint_torque_Nm"]] for k, r in runs.items()],
)  # fmt: skip
print(f"adaptive V: {runs['adaptive'].V[0]:.4g} -> {runs['adaptive'].V[-1]:.4g}, largest step "
      f"{np.diff(runs['adaptive'].V).max():.2e}")  # fmt: skip

# %% [markdown]
# ## The generated code says the same
#
# The checks above ran on the generated functions; they must hold to round-off.

# %%
assert worst["skew"] < 1e-6 and worst["Y"] < 1e-10
assert worst_X < 1e-12 and worst_tau < 1e-10 and worst_printed < 1e-12
assert np.diff(runs["adaptive"].V).max() <= 0
assert (
    runs["computed_torque"].metrics()["max_position_error_mm"]
    > runs["adaptive"].metrics()["rms_position_error_mm"]
)
markdown(f"notebook ran in {time.perf_counter() - t_start:.1f} s")
