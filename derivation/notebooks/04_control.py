# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 4. Control: the adaptive and the robust law on the cooperative system
#
# The paper controls the reduced cooperative model $X(q)\ddot q + C_r(q, \dot q)\dot q + G_r(q) =
# \tau$ (system `"paper"`, notebook 2) with two laws built on the same regressor
# $Y(q, \dot q, v, a)$: an adaptive law (Eqs. 11-21) that estimates $\pi$ on line, and a robust law
# (Eqs. 23-30) that works with a fixed guess $\pi_0$ and a bound $\rho$ on its error. This notebook
# shows both laws as the code writes them, the Lyapunov function behind each, and one short run
# of each on the paper's straight-line task, simulated on the generated functions.
#
# The laws live in `coopgen/control/`, one class per controller, written once over a small array
# namespace so that the simulator can compose them with numpy or CasADi. Here they are handed a
# third namespace, sympy's matrix symbols, and print themselves: the formulas below are the code's,
# not a transcription.

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from coopgen_derive.notebooks.render import equation, markdown, table

import coopgen
from coopgen import control as controllers
from coopgen import sim
from coopgen.paper.scenario import paper_controller, paper_path
from coopgen.tasks import QuinticTimeLaw, joint_reference

t_start = time.perf_counter()
model = coopgen.load_model("paper")
n, p = model.n, model.n_params
print(model)


class SympyOps:
    """The operations the laws use, on sympy matrix expressions (gains as diagonal matrices)."""

    @staticmethod
    def matmul(x, y):
        return x * y

    @staticmethod
    def transpose(x):
        return x.T if isinstance(x, sp.MatrixExpr) else x  # a scalar is its own transpose

    fabs = staticmethod(sp.Abs)
    fmax = staticmethod(sp.Max)


class Inverse:
    """``x / K`` in the code, for a diagonal gain K kept as a vector, is K^-1 x."""

    def __init__(self, K):
        self.K = K

    def __rtruediv__(self, x):
        return self.K.I * x


S = SympyOps()
M = sp.MatrixSymbol
q, qd = M("q", n, 1), M(r"\dot{q}", n, 1)
q_d, qd_d, qdd_d = M("q_d", n, 1), M(r"\dot{q}_d", n, 1), M(r"\ddot{q}_d", n, 1)
Lam, K_D, K_pi = M(r"\Lambda", n, n), M("K_D", n, n), M(r"K_\pi", p, p)
Y = M(r"Y(q, \dot{q}, v_0, a_0)", n, p)
pi_hat, pi_true, pi0 = M(r"\hat{\pi}", p, 1), M(r"\pi", p, 1), M(r"\pi_0", p, 1)

# %% [markdown]
# ## Errors and reference signals
#
# Both laws share one sign convention (the paper's robust section flips it; paper-notes fixes
# one): the error is $e = q_d - q$, and the reference velocity $v_0$ and acceleration $a_0$ lead the
# desired trajectory by $\Lambda e$. Their difference from the actual velocity, $\sigma$, is the
# "sliding" variable: $\sigma = 0$ means $\dot e = -\Lambda e$, an exponentially decaying error.

# %%
e, ed, v0, a0, sigma = controllers.tracking_errors(q, qd, q_d, qd_d, qdd_d, Lam)
for name, x in [("e", e), (r"\dot e", ed), ("v_0", v0), ("a_0", a0), (r"\sigma", sigma)]:
    equation(name, x)
e_sym, sigma_sym = M("e", n, 1), M(r"\sigma", n, 1)
# For display: the error, sigma and the parameter error by name (the code's 1/2 is the float 0.5).
pi_err, pi_err_sym = pi_hat - pi_true, M(r"\tilde{\pi}", p, 1)
short = {
    sigma: sigma_sym,
    e: e_sym,
    pi_err: pi_err_sym,
    sigma.T: sigma_sym.T,
    e.T: e_sym.T,
    pi_err.T: pi_err_sym.T,
    sp.Float(0.5): sp.Symbol(r"\tfrac{1}{2}"),
}

# %% [markdown]
# ## The adaptive law (Eqs. 13, 21)
#
# The torque is the model's inverse dynamics along $(v_0, a_0)$ with the current estimate
# $\hat\pi$, plus a damping term; the estimate moves along $Y^T\sigma$:

# %%
tau_a, rate = controllers.adaptive_law(Y, sigma_sym, pi_hat, K_D, Inverse(K_pi), ops=S, sign=1)
equation(r"\tau", tau_a)
equation(r"\dot{\hat\pi}", rate)

# %% [markdown]
# Optionally (Section VIII) each estimate is kept in a box $[\pi_{lo}, \pi_{hi}]$: a component stops
# at its bound and resumes as soon as its rate points back inside. The run below uses the box
# [Table II, Table III].
#
# **Why it is stable.** With $\tilde\pi = \hat\pi - \pi$, the closed loop is
# $X\dot\sigma + C_r\sigma + K_D\sigma = -Y\tilde\pi$. The simulator's Lyapunov function is

# %%
H_r = M("X(q)", n, n)
adaptive = controllers.AdaptiveController(lam=Lam, kd=K_D, kpi=K_pi, pi_hat0=pi_hat)
V_a = adaptive.lyapunov(S, H_r, q, qd, (q_d, qd_d, qdd_d), pi_hat, pi_true).xreplace(short)
equation("V", V_a)

# %% [markdown]
# (the paper's Eq. 17 with $B = 2\Lambda K_D$). Along the closed loop, the skew-symmetry of
# $\dot X - 2C_r$ (notebook 2) cancels the velocity-product terms and the adaptation law cancels the
# parameter term, leaving $\dot V = -\dot e^T K_D \dot e - e^T \Lambda K_D \Lambda e \le 0$ (Eq. 22).
# $V$ is bounded below and never increases; $e \to 0$ follows by Barbalat's lemma. Nothing forces
# $\hat\pi \to \pi$: only the base parameter combinations are excited, and only if the trajectory is
# rich enough.
#
# ## The robust law (Eqs. 26, 30)
#
# The robust law uses fixed nominal parameters $\pi_0$ (Table III) and adds a correction $u$ sized
# by the bound $|\pi_{0,i} - \pi_i| \le \rho_i$ (Table IV), per parameter:

# %%
y, sig, k_d, p0, rho_i, eps_i, w_i = sp.symbols(r"y \sigma k_D \pi_0 \rho_i \varepsilon_i w_i", real=True)
tau_1, u_1, w_1 = controllers.robust_law(y, sig, p0, rho_i, eps_i, k_d, ops=S, sign=1)
markdown("For one joint and one parameter (regressor entry $y$), the code computes")
equation("w", w_1)
equation("u", u_1)
equation(r"\tau", tau_1)
_, u_i, _ = controllers.robust_law(sp.S.One, w_i, sp.S.Zero, rho_i, eps_i, sp.S.Zero, ops=S, sign=1)
markdown("and in general, for each component $w_i$ of $w$:")
equation("u_i", u_i)

# %% [markdown]
# $u_i = \rho_i w_i / \max(|w_i|, \varepsilon_i)$ is Eq. 30 in one expression: $\rho_i\,\mathrm{sgn}(w_i)$
# outside the boundary layer $|w_i| > \varepsilon_i$, the straight line $\rho_i w_i / \varepsilon_i$
# inside it (the printed Eq. 30 tests $v_i > \varepsilon_i$ where it needs $|v_i|$, and carries the
# opposite sign because its $\sigma$ does). Outside the layer $\sigma^T Y u = \sum_i \rho_i |w_i|$
# dominates the parameter error term $\sigma^T Y (\pi_0 - \pi)$, so the same function
# $V = \tfrac12\sigma^T X \sigma + e^T\Lambda K_D e$ (no parameter term) decreases; inside, the error
# settles in a small set whose size is set by $\varepsilon$ (uniform ultimate boundedness). The
# shape of $u_i$:

# %%
ws = np.linspace(-3, 3, 601)
f_u = sp.lambdify((w_i, rho_i, eps_i), u_i, "numpy")
fig, ax = plt.subplots(figsize=(5, 2.6))
for eps in (0.5, 1.0):
    ax.plot(ws, f_u(ws, 1.0, eps), label=rf"$\varepsilon_i = {eps}$")
ax.set_xlabel("$w_i$")
ax.set_ylabel(r"$u_i / \rho_i$")
ax.grid(alpha=0.3)
ax.legend()
plt.show()

# %% [markdown]
# ## One short run of each
#
# The paper's straight-line task: the tool point of arm 1 moves from $P_1$ to $P_2$ in 2 s on a
# quintic time law, then holds. The plant is the generated `"paper"` model with the true parameters
# of Table II; the adaptive law starts from $\hat\pi(0)$ = Table III, the robust law uses
# $\pi_0$ = Table III and $\rho$ = Table IV; gains are the figure captions'. To keep this notebook
# quick the run uses a coarser step than `coopgen reproduce` (RK4 with $\Delta t = 1$ ms instead of
# 0.1 ms), which changes the errors only in their later digits.

# %%
DT, DURATION = 1e-3, 3.0
steps, grid = sim.reference_times(DURATION, DT)
ref = joint_reference(model, paper_path("line"), grid, QuinticTimeLaw())
logs = {}
for kind in ("adaptive", "robust"):
    t0 = time.perf_counter()
    ctrl = paper_controller(model, kind, "line")
    logs[kind] = sim.simulate(model, ref, ctrl, plant="table2", duration=DURATION, dt=DT)
    print(f"{kind:<9} {steps} steps in {time.perf_counter() - t0:.2f} s")
    markdown(f"**{kind}**: Lambda = {ctrl.lam}, K_D = {ctrl.kd}")

# %%
fig, axes = plt.subplots(1, 3, figsize=(12, 3.2), sharex=True)
for j, ax in enumerate(axes):
    for kind, log in logs.items():
        ax.plot(log.t, np.degrees(log.e[:, j]), "-" if kind == "adaptive" else "--", label=kind)
    ax.set_title(f"joint {j + 1}")
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)
axes[0].set_ylabel("tracking error $e_j$ (deg)")
axes[0].legend()
fig.tight_layout()
plt.show()
rows = []
for kind, log in logs.items():
    m = log.metrics()
    rows.append(
        [kind, *[f"{x:.3g}" for x in m["max_abs_error_deg"]], *[f"{x:.3g}" for x in m["final_abs_error_deg"]]]
    )
table(["law", "max abs e1 (deg)", "e2", "e3", "final abs e1 (last s)", "e2", "e3"], rows)

# %% [markdown]
# The Lyapunov function of the adaptive run (plant = model, so the argument above applies exactly)
# and the estimates. The box keeps each estimate in [Table II, Table III]; no estimate needs to reach
# its true value (Table II) for the tracking error to vanish.

# %%
la = logs["adaptive"]
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 3.2))
ax1.plot(la.t, la.V)
ax1.set_yscale("log")
ax1.set_xlabel("t (s)")
ax1.set_title("adaptive: V(t)")
ax1.grid(alpha=0.3)
width = model.param_sets["table3"] - model.param_sets["table2"]
moving = np.flatnonzero(width > 0)  # pi1's box has width 0 (Tables II and III agree): it stays put
rel = (la.pi_hat[:, moving] - model.param_sets["table2"][moving]) / width[moving]
ax2.plot(la.t, rel)
ax2.legend([model.param_names[k] for k in moving], fontsize=7, ncol=4, loc="center right")
ax2.set_xlabel("t (s)")
ax2.set_title(r"$(\hat\pi - \pi_{II}) / (\pi_{III} - \pi_{II})$ (0: Table II, 1: Table III)")
ax2.grid(alpha=0.3)
fig.tight_layout()
plt.show()
lr = logs["robust"]
sat = np.abs(lr.w) > 1.0
markdown(
    f"Robust run: the correction u is saturated ($|w_i| > \\varepsilon_i$) in "
    f"{100 * sat.mean():.1f} % of the (step, parameter) samples."
)

# %% [markdown]
# ## The simulation ran on the generated code, with these very laws
#
# The simulator runs the whole closed loop in the system's generated C (`<prefix>_simulate_<law>`,
# RK4 of the generated forward dynamics under the generated controller step; the CasADi and plain
# Python engines compute the same to 1e-9).
# Its logged torques must equal the controllers' reference functions evaluated on the logged
# states (which call the generated regressor), and the adaptive run's $V$ must not increase beyond
# the integration error.

# %%
ctrl_a = paper_controller(model, "adaptive", "line")
ctrl_r = paper_controller(model, "robust", "line")
sets = model.param_sets
worst = 0.0
for k in np.linspace(0, len(la.t) - 2, 25).astype(int):
    tau, _ = controllers.adaptive_step(
        model,
        la.q[k],
        la.qd[k],
        la.q_des[k],
        la.qd_des[k],
        la.qdd_des[k],
        la.pi_hat[k],
        ctrl_a.lam,
        ctrl_a.kd,
        ctrl_a.kpi,
        sets["table2"],
        sets["table3"],
    )
    worst = max(worst, float(np.max(np.abs(tau - la.tau[k]))))
    tau, _ = controllers.robust_step(
        model,
        lr.q[k],
        lr.qd[k],
        lr.q_des[k],
        lr.qd_des[k],
        lr.qdd_des[k],
        sets["table3"],
        sets["table4"],
        np.full(p, ctrl_r.eps),
        ctrl_r.lam,
        ctrl_r.kd,
    )
    worst = max(worst, float(np.max(np.abs(tau - lr.tau[k]))))
print(f"logged torque vs controllers.*_step on the logged state: {worst:.2e} N m")
assert worst < 1e-9
rise = float(np.max(np.diff(la.V)))
print(f"largest step-to-step change of V: {rise:.2e} (V(0) = {la.V[0]:.3g}, V(end) = {la.V[-1]:.3g})")
assert rise <= 1e-6 * la.V[0]
for log in logs.values():
    m = log.metrics()
    assert max(m["max_abs_error_deg"]) < 1.0  # fractions of a degree, as in Figs. 2-4
print(f"notebook ran in {time.perf_counter() - t_start:.1f} s")
