"""A derived system's saved CasADi ``Function`` objects, with named inputs and outputs."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import sympy as sp

from ...derive.system import DerivedSystem
from .printer import spd_solve, to_casadi


def system_functions(sys: DerivedSystem) -> dict[str, ca.Function]:
    if sys.H is None:  # built directly in CasADi (a reduction through inverse kinematics)
        return dict(sys.functions)
    n, p = sys.n, len(sys.pi)
    q, qd, v, a = (ca.SX.sym(s, n) for s in ("q", "qd", "v", "a"))
    pi = ca.SX.sym("pi", p)
    symbols: dict[sp.Symbol, ca.SX] = {}
    for syms, sx in ((sys.q, q), (sys.qd, qd), (sys.v, v), (sys.a, a), (sys.pi, pi)):
        for i, s in enumerate(syms):
            symbols[s] = sx[i]
    H, C, G, Y, pos, J, jdq = to_casadi(
        [sys.H, sys.C, sys.G, sys.Y, sys.tool_position, sys.tool_jacobian, sys.tool_jdot_qd], symbols
    )
    qdd = ca.SX.sym("qdd", n)
    tau = ca.SX.sym("tau", n)
    return {
        "H": ca.Function("H", [q, pi], [H], ["q", "pi"], ["H"]),
        "C": ca.Function("C", [q, qd, pi], [C], ["q", "qd", "pi"], ["C"]),
        "G": ca.Function("G", [q, pi], [G], ["q", "pi"], ["G"]),
        "Y": ca.Function("Y", [q, qd, v, a], [Y], ["q", "qd", "v", "a"], ["Y"]),
        "inverse_dynamics": ca.Function(
            "inverse_dynamics", [q, qd, qdd, pi], [H @ qdd + C @ qd + G], ["q", "qd", "qdd", "pi"], ["tau"]
        ),
        "forward_dynamics": ca.Function(
            "forward_dynamics",
            [q, qd, tau, pi],
            [spd_solve(H, tau - C @ qd - G)],
            ["q", "qd", "tau", "pi"],
            ["qdd"],
        ),
        "tool_position": ca.Function("tool_position", [q], [pos], ["q"], ["p"]),
        "tool_jacobian": ca.Function("tool_jacobian", [q], [J], ["q"], ["J"]),
        "tool_jdot_qd": ca.Function("tool_jdot_qd", [q, qd], [jdq], ["q", "qd"], ["Jdot_qd"]),
        **sys.functions,
    }


def emit(sys: DerivedSystem, folder: Path) -> dict[str, dict[str, int]]:
    """Save each Function as ``<name>.casadi``; return per-function operation counts."""
    counts = {}
    for name, f in system_functions(sys).items():
        f.save(str(folder / f"{name}.casadi"))
        counts[name] = {"instructions": int(f.n_instructions()), "nodes": int(f.n_nodes())}
    return counts

