"""A tape program as CasADi SX Functions: one SX node per step, in order, so the graph CasADi
serialises is the shared recursion, not an expanded matrix.

    program = forms.program("H")
    H = tape_function(program, "H", ["q", "pi"], ["H"])
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import sympy as sp

from ...derive.tape import Program
from .printer import SympyToCasadi


def tape_function(
    program: Program,
    name: str,
    inputs: Sequence[str],
    outputs: Sequence[str] | None = None,
) -> ca.Function:
    """``program``'s outputs (default: all, in its order) as an SX Function of the input arrays
    ``inputs`` (each a column vector; an array the program does not read is accepted and unused).
    sin(q_i) and cos(q_i) are computed once per joint from ``q``."""
    outputs = list(outputs if outputs is not None else program.outputs)
    args = {a: ca.SX.sym(a, len(program.inputs[a])) for a in inputs}
    symbols: dict[sp.Symbol, ca.SX] = {}
    for a, sx in args.items():
        for k, s in enumerate(program.inputs[a]):
            symbols[s] = sx[k]
    if program.angles:
        if "q" not in args:
            raise ValueError(f"{name}: the program reads sin/cos of q, so 'q' must be an input")
        for i, (s, c) in program.angles.items():
            symbols[s], symbols[c] = ca.sin(args["q"][i]), ca.cos(args["q"][i])
    missing = sorted(str(s) for s in program.used if s not in symbols)
    if missing:
        raise ValueError(f"{name}: the program reads {missing[0]}, which is not among the inputs {list(inputs)}")
    conv = SympyToCasadi(symbols)
    for sym, e in program.steps:
        conv.memo[sym] = conv(e)
    results = []
    for o in outputs:
        m = program.outputs[o]
        entries = [conv(x) for x in m]
        results.append(ca.reshape(ca.vertcat(*entries), m.cols, m.rows).T)
    return ca.Function(name, [args[a] for a in inputs], results, list(inputs), outputs)
