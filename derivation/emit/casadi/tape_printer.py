"""A tape program as CasADi SX Functions: one SX node per step, in order, so the graph CasADi
serialises is the shared recursion, not an expanded matrix.

    program = forms.program("H")
    H = tape_function(program, "H", ["q", "pi"], ["H"])
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np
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
        raise ValueError(
            f"{name}: the program reads {missing[0]}, which is not among the inputs {list(inputs)}"
        )
    conv = SympyToCasadi(symbols)
    for sym, e in program.steps:
        conv.memo[sym] = conv(e)
    results = []
    for o in outputs:
        m = program.outputs[o]
        entries = [conv(x) for x in m]
        results.append(ca.reshape(ca.vertcat(*entries), m.cols, m.rows).T)
    return ca.Function(name, [args[a] for a in inputs], results, list(inputs), outputs)


def evaluate_batch(function: ca.Function, *arrays: np.ndarray) -> np.ndarray:
    """``function``'s first output at N states at once (CasADi's map): each argument is (N, k), or
    (k,) for a value shared by all states; returns (N, rows, cols)."""
    values = [np.asarray(a, dtype=float) for a in arrays]
    count = max((a.shape[0] for a in values if a.ndim == 2), default=1)
    cols = [np.tile(a[:, None], (1, count)) if a.ndim == 1 else a.T for a in values]
    out = np.asarray(function.map(count)(*[ca.DM(c) for c in cols]))
    return out.reshape(function.size1_out(0), count, function.size2_out(0)).transpose(1, 0, 2)
