"""sympy -> CasADi SX: expressions go through sympy's CSE first, and each shared subexpression becomes
one SX node, so the graph CasADi serialises is as small as the CSE made it.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import sympy as sp

from coopgen.contract import FUNCTIONS

_FUNCS: dict[type, Callable] = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.exp: ca.exp,
    sp.log: ca.log,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.atan: ca.atan,
    sp.Abs: ca.fabs,
}


class SympyToCasadi:
    """Translate sympy expressions over known symbols into CasADi SX, with memoisation."""

    def __init__(self, symbols: dict[sp.Symbol, ca.SX]):
        self.memo: dict[sp.Basic, ca.SX] = dict(symbols)

    def __call__(self, e: sp.Basic) -> ca.SX:
        hit = self.memo.get(e)
        if hit is not None:
            return hit
        out = self._convert(e)
        self.memo[e] = out
        return out

    def _convert(self, e: sp.Basic) -> ca.SX:
        if e.is_Number or (e.is_number and not e.free_symbols):
            return ca.SX(float(e))
        if isinstance(e, sp.Symbol):
            raise KeyError(f"symbol {e} has no CasADi counterpart")
        if e.is_Add:
            args = [self(x) for x in e.args]
            out = args[0]
            for x in args[1:]:
                out = out + x
            return out
        if e.is_Mul:
            args = [self(x) for x in e.args]
            out = args[0]
            for x in args[1:]:
                out = out * x
            return out
        if e.is_Pow:
            base, expo = e.args
            b = self(base)
            if expo == sp.Rational(1, 2):
                return ca.sqrt(b)
            if expo.is_Integer:
                k = int(expo)
                if k == 2:
                    return b * b
                return b**k if k > 0 else 1 / (b**-k)
            return b ** self(expo)
        if isinstance(e, sp.atan2):
            return ca.atan2(self(e.args[0]), self(e.args[1]))
        f = _FUNCS.get(type(e))
        if f is not None:
            return f(self(e.args[0]))
        raise NotImplementedError(f"no CasADi translation for {type(e).__name__}: {e}")


def to_casadi(exprs: list[sp.Matrix], symbols: dict[sp.Symbol, ca.SX]) -> list[ca.SX]:
    """CSE over all matrices together, then translate; returns one SX per input matrix."""
    flat = [x for m in exprs for x in m]
    replacements, reduced = sp.cse(flat, order="canonical")
    conv = SympyToCasadi(symbols)
    for sym, sub in replacements:
        conv.memo[sym] = conv(sub)
    out, k = [], 0
    for m in exprs:
        entries = [conv(x) for x in reduced[k : k + len(m)]]
        k += len(m)
        out.append(ca.reshape(ca.vertcat(*entries), m.cols, m.rows).T if entries else ca.SX(m.rows, m.cols))
    return out


def spd_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """A^-1 b for a symmetric positive definite A through its Cholesky factor: CasADi's symbolic
    ``solve`` does not pivot, and its backward error grows with A's condition number."""
    R = ca.chol(A)
    return ca.solve(R, ca.solve(R.T, b))


def contract_function(name: str, values: dict[str, ca.SX]) -> ca.Function:
    """The CasADi Function of the contract's ``name`` (``coopgen.contract.FUNCTIONS``), its inputs
    and outputs taken from ``values`` by the contract's argument names, in the contract's order."""
    spec = FUNCTIONS[name]
    missing = [a for a in spec.inputs + spec.outputs if a not in values]
    if missing:
        raise ValueError(f"function {name}: no value for {missing}")
    return ca.Function(
        name,
        [values[a] for a in spec.inputs],
        [values[a] for a in spec.outputs],
        list(spec.inputs),
        list(spec.outputs),
    )
