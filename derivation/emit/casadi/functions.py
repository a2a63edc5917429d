"""A derived system's saved CasADi ``Function`` objects, with named inputs and outputs."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import sympy as sp

from coopgen.contract import ARGS, FUNCTIONS, KINEMATICS

from ...derive.recursive import CONTRACT_OUTPUTS, RecursiveForms
from ...derive.system import DerivedSystem
from .printer import contract_function, spd_solve, to_casadi
from .tape_printer import tape_function


def forms_functions(forms: RecursiveForms) -> dict[str, ca.Function]:
    """The contract's functions from an arm's recursive forms: one SX node per tape step."""
    sizes = {"n": forms.n, "p": len(forms.param_names)}
    out = {}
    for name, outputs in CONTRACT_OUTPUTS.items():
        spec = FUNCTIONS[name]
        args = {a: ca.SX.sym(a, ARGS[a].size(sizes)[0]) for a in spec.inputs}
        solve = name == "forward_dynamics"  # the forms give H and h; tau enters the solve
        reads = [a for a in spec.inputs if not (solve and a == "tau")]
        f = tape_function(forms.program(*outputs), name, reads, outputs)
        results = f.call([args[a] for a in reads])
        if solve:
            H, h = results
            results = [spd_solve(H, args["tau"] - h)]
        ins = [args[a] for a in spec.inputs]
        out[name] = ca.Function(name, ins, results, list(spec.inputs), list(spec.outputs))
    return out


def system_functions(sys: DerivedSystem) -> dict[str, ca.Function]:
    if sys.H is None and sys.forms is not None:  # an arm: from its recursive forms
        return {**forms_functions(sys.forms), **sys.functions}
    if sys.H is None:  # built directly in CasADi (a reduction through inverse kinematics)
        return dict(sys.functions)
    n, p = sys.n, len(sys.pi)
    q, qd, v, a = (ca.SX.sym(s, n) for s in ("q", "qd", "v", "a"))
    pi = ca.SX.sym("pi", p)
    symbols: dict[sp.Symbol, ca.SX] = {}
    for syms, sx in ((sys.q, q), (sys.qd, qd), (sys.v, v), (sys.a, a), (sys.pi, pi)):
        for i, s in enumerate(syms):
            symbols[s] = sx[i]
    H, C, G, Y, pos, Jp, jpdq, R, J, jdq = to_casadi(
        [
            sys.H, sys.C, sys.G, sys.Y, sys.tool_position, sys.tool_jacobian, sys.tool_jdot_qd,
            sys.tool_rotation, sys.tool_frame_jacobian, sys.tool_frame_jdot_qd,
        ],
        symbols,
    )  # fmt: skip
    qdd, tau = ca.SX.sym("qdd", n), ca.SX.sym("tau", n)
    values = {
        "q": q, "qd": qd, "v": v, "a": a, "pi": pi, "qdd": qdd, "tau": tau,
        "H": H, "C": C, "G": G, "Y": Y, "p": pos, "R": R, "J": J, "jdot_qd": jdq, "Jp": Jp, "jpdot_qd": jpdq,
    }  # fmt: skip
    out = {}
    for name in ("H", "C", "G", "Y", *KINEMATICS):
        out[name] = contract_function(name, values)
    # inverse and forward dynamics share argument names with their results (tau, qdd)
    out["inverse_dynamics"] = contract_function("inverse_dynamics", {**values, "tau": H @ qdd + C @ qd + G})
    out["forward_dynamics"] = contract_function(
        "forward_dynamics", {**values, "qdd": spd_solve(H, tau - C @ qd - G)}
    )
    return {**out, **sys.functions}


def emit(sys: DerivedSystem, folder: Path) -> dict[str, dict[str, int]]:
    """Save each Function as ``<name>.casadi``; return per-function operation counts."""
    counts = {}
    for name, f in system_functions(sys).items():
        f.save(str(folder / f"{name}.casadi"))
        counts[name] = {"instructions": int(f.n_instructions()), "nodes": int(f.n_nodes())}
    return counts
