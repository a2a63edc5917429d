"""An arm's dynamics, regressor and tool kinematics as recursions on one tape.

``recursive_forms(desc)`` writes, on a single tape (so that what two outputs share is written once):

=================  =========================================  ===================================
output             value                                      inputs of its function
=================  =========================================  ===================================
H                  joint-space inertia (CRBA)                 q, pi
C                  Christoffel C(q, q')                       q, qd, pi
G                  gravity torques                            q, pi
h                  C(q, q') q' + G(q)                         q, qd, pi
tau                inverse dynamics H q'' + C q' + G          q, qd, qdd, pi
qdd                forward dynamics H^-1 (tau - h)            q, qd, tau, pi
Y                  Slotine-Li regressor, Y pi = H a + C v + G q, qd, v, a
p, R               tool position and rotation                 q
J                  6 x n geometric Jacobian of the tool       q
Jdot_qd            J'(q, q') q' (6)                           q, qd
=================  =========================================  ===================================

Forward dynamics is written both ways, through H's LDL^T factor (after CRBA and the bias forces)
and by the articulated-body algorithm, and ``qdd`` is the one with fewer operations (for the
shipped arms, UR5 and Panda: LDL^T; ``forms.forward_dynamics`` records both counts). A named
parameterisation has no per-body inertias, so its forward dynamics is always LDL^T.

The description's quantities are substituted by their numbers. ``pi`` is the description's
parameter vector: the ten standard parameters per body (Pinocchio's order) or a named
parameterisation, whose dynamics come from the named regressor (``named.py``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..describe.arm import ArmDescription
from .articulated import forward_dynamics_aba
from .base_parameters import BaseParameters, numeric_base_parameters
from .dynamics import standard_values
from .named import NamedMap, named_dynamics
from .recursions import coriolis_matrix, ldl_solve, mass_matrix, newton_euler, regressor
from .spatial import Joint, joint
from .tape import Program, Tape, number
from .toolframe import tool_frame

METHODS = {"ldl": "LDL^T of H", "aba": "articulated-body algorithm"}
SIGNATURES: dict[str, list[str]] = {
    "H": ["q", "pi"],
    "C": ["q", "qd", "pi"],
    "G": ["q", "pi"],
    "h": ["q", "qd", "pi"],
    "tau": ["q", "qd", "qdd", "pi"],
    "qdd": ["q", "qd", "tau", "pi"],
    "qdd_ldl": ["q", "qd", "tau", "pi"],
    "qdd_aba": ["q", "qd", "tau", "pi"],
    "Y": ["q", "qd", "v", "a"],
    "p": ["q"],
    "R": ["q"],
    "J": ["q"],
    "Jdot_qd": ["q", "qd"],
    "Jp": ["q"],
    "Jpdot_qd": ["q", "qd"],
}

# The contract's functions (coopgen.contract) as outputs of the forms, in the contract's output
# order; forward dynamics is H and h, solved by the emitter through H's Cholesky factor (which
# refuses an H that is not positive definite, on every backend alike).
CONTRACT_OUTPUTS: dict[str, list[str]] = {
    "H": ["H"],
    "C": ["C"],
    "G": ["G"],
    "Y": ["Y"],
    "inverse_dynamics": ["tau"],
    "forward_dynamics": ["H", "h"],
    "tool_position": ["p"],
    "tool_pose": ["p", "R"],
    "tool_jacobian": ["J"],
    "tool_jdot_qd": ["Jdot_qd"],
    "tool_point_jacobian": ["Jp"],
    "tool_point_jdot_qd": ["Jpdot_qd"],
}


@dataclass
class RecursiveForms:
    tape: Tape
    n: int
    param_names: list[str]
    nominal: list[float]
    build_seconds: dict[str, float] = field(default_factory=dict)
    # how qdd is computed, and the operation count of each way that was written
    forward_dynamics: dict[str, object] = field(default_factory=dict)

    def program(self, *names: str) -> Program:
        return self.tape.program(names)

    def regressor_batch(self, q: np.ndarray, qd: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Y at N states, (N, n, p), by the tape's numpy interpreter."""
        return self.program("Y").evaluate({"q": q, "qd": qd, "v": v, "a": a})["Y"]

    def base_parameters(self) -> BaseParameters:
        """The identifiable combinations of pi, from the regressor at the derivation's sample states."""
        return numeric_base_parameters(self.regressor_batch, self.n)

    def signature(self, *names: str) -> list[str]:
        """The input arrays of a function computing ``names``, in the project's order."""
        order = ["q", "qd", "v", "a", "qdd", "tau", "pi"]
        wanted = {a for n in names for a in SIGNATURES[n]}
        return [a for a in order if a in wanted]


def gravity_of(desc: ArmDescription) -> sp.Expr:
    return sp.nsimplify(desc.gravity, rational=True)


def chain_joints(t: Tape, desc: ArmDescription, subs: dict[sp.Symbol, sp.Expr]) -> list[Joint]:
    q = t.array("q", desc.n)
    out = []
    for i, link in enumerate(desc.links):
        origin = [number(sp.sympify(x).xreplace(subs)) for x in link.joint_origin]
        out.append(joint(t, i, link.joint_type, origin, link.joint_rpy, link.joint_axis, q[i]))
    return out


def _column(xs) -> list[list[sp.Expr]]:
    return [[x] for x in xs]


class _Timed:
    """Writes outputs on the tape and records the seconds each took since the previous one."""

    def __init__(self, t: Tape):
        self.t, self.seconds, self.clock = t, {}, time.perf_counter()

    def __call__(self, name: str, rows) -> None:
        self.t.output(name, rows)
        now = time.perf_counter()
        self.seconds[name], self.clock = now - self.clock, now


def _standard(t: Tape, desc: ArmDescription, joints: list[Joint], done: _Timed, g: sp.Expr):
    """H, C, G, h, tau, Y in the ten standard parameters per body; returns (H, h, nominal)."""
    n = desc.n
    qd, v, a, qdd, tau = (t.inputs[k] for k in ("qd", "v", "a", "qdd", "tau"))
    zero = [sp.Integer(0)] * n
    pi = t.array("pi", 10 * n)
    params = [pi[10 * i : 10 * i + 10] for i in range(n)]
    done("Y", regressor(t, joints, qd, v, a, g))
    H = mass_matrix(t, joints, params)
    done("H", H)
    done("G", _column(newton_euler(t, joints, params, zero, zero, zero, g)))
    h = newton_euler(t, joints, params, qd, qd, zero, g)
    done("h", _column(h))
    done("tau", _column(newton_euler(t, joints, params, qd, qd, qdd, g)))
    done("C", coriolis_matrix(t, joints, params, qd))
    t.output("qdd_aba", _column(forward_dynamics_aba(t, joints, params, qd, tau, g)))
    nominal = [float(sp.sympify(x).subs(desc.quantities)) for link in standard_values(desc) for x in link]
    return H, h, nominal


def _named(t: Tape, desc: ArmDescription, done: _Timed, g: sp.Expr):
    """The same outputs in a named parameterisation, from the named regressor."""
    qd, v, a, qdd = (t.inputs[k] for k in ("qd", "v", "a", "qdd"))
    pi = t.array("pi", len(desc.parameterization.names))
    nm = NamedMap.of(desc)
    kept = {s: x for s, x in desc.quantities.items() if s not in nm.keep}
    with nm.keeping(t):
        dyn = named_dynamics(t, nm, chain_joints(t, desc, kept), qd, v, a, qdd, g, pi)
    for name in ("Y", "H", "G", "h", "tau", "C"):
        done(name, dyn[name])
    return dyn["H"], [row[0] for row in dyn["h"]], nm.nominal


def recursive_forms(desc: ArmDescription) -> RecursiveForms:
    """Every output of the table above, on one tape."""
    t = Tape()
    n = desc.n
    for name in ("q", "qd", "v", "a", "qdd", "tau"):
        t.array(name, n)
    joints = chain_joints(t, desc, desc.quantities)
    g = gravity_of(desc)
    done = _Timed(t)
    tool = [number(sp.sympify(x).xreplace(desc.quantities)) for x in desc.tool_point]
    frame = tool_frame(t, joints, desc.tool_link, tool, desc.tool_rpy, t.inputs["qd"])
    done("p", _column(frame.position))
    done("R", frame.rotation)
    done("J", frame.jacobian)
    done("Jdot_qd", _column(frame.jdot_qd))
    done("Jp", frame.jacobian[:3])  # the tool point's Jacobian: the linear rows
    done("Jpdot_qd", _column(frame.jdot_qd[:3]))
    if desc.parameterization.expressions is None:
        H, h, nominal = _standard(t, desc, joints, done, g)
    else:
        H, h, nominal = _named(t, desc, done, g)
    b = [t.let(x - y) for x, y in zip(t.inputs["tau"], h)]
    t.output("qdd_ldl", _column(ldl_solve(t, H, b)))
    costs = {
        k: sum(t.program([f"qdd_{k}"]).ops().values()) for k in ("ldl", "aba") if f"qdd_{k}" in t.outputs
    }
    method = min(costs, key=lambda k: (costs[k], k != "ldl"))
    done("qdd", t.outputs[f"qdd_{method}"])
    forms = RecursiveForms(t, n, list(desc.parameterization.names), nominal, done.seconds)
    forms.forward_dynamics = {
        "method": METHODS[method],
        "operations": {METHODS[k]: c for k, c in costs.items()},
    }
    return forms
