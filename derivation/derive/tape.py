"""A straight-line program of scalar sympy assignments: the shared, unexpanded form of a recursion.

Every non-trivial scalar a recursion computes becomes one fresh symbol ``t<k> = <small expression of
earlier symbols>``; numbers are folded as the tape is written (a product with zero vanishes, a
product with one is its factor), so the many zeros of an axis-aligned description never reach the
program, and an expression the tape has seen before is not written twice. The tape grows linearly
with the work the recursion does and is never expanded.

Inputs are named arrays (``q``, ``qd``, ``v``, ``a``, ``pi``, ...) and, per revolute joint, its sine
and cosine; a printer computes those once per joint. Outputs are named matrices. ``program`` cuts the
tape down to what some outputs need (dead-code elimination).

A tape may also keep some symbols (a description's lengths) as polynomial variables: an expression
that contains them is split by monomial and each coefficient is assigned on its own, so the values
are polynomials in the kept symbols with tape coefficients. The parameter map of a named
parameterisation matches those monomials (``named.py``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..emit.c.printer import count_ops


def number(x: float | sp.Expr) -> sp.Expr:
    """A description's number as a sympy number, integral floats (1.0, -0.0) as exact integers."""
    e = sp.sympify(x)
    if isinstance(e, sp.Float) and e == int(e):
        return sp.Integer(int(e))
    return e


def _is_cheap(e: sp.Expr) -> bool:
    """Atoms and c * atom stay as they are: the next operation absorbs them for free."""
    if e.is_Atom:
        return True
    return e.is_Mul and len(e.args) == 2 and e.args[0].is_Number and e.args[1].is_Atom


@dataclass
class Program:
    """The part of a tape some outputs need, in order."""

    steps: list[tuple[sp.Symbol, sp.Expr]]
    outputs: dict[str, sp.Matrix]
    inputs: dict[str, list[sp.Symbol]]  # every array of the tape (whether used or not)
    angles: dict[int, tuple[sp.Symbol, sp.Symbol]]  # joint -> (sin, cos) the program reads
    used: set[sp.Symbol] = field(default_factory=set)  # inputs (and sines, cosines) it reads

    def ops(self) -> dict[str, int]:
        """Operations as printed: add, mul, div, neg (see printer.count_ops), sin and cos."""
        tally = count_ops([e for _, e in self.steps] + [x for m in self.outputs.values() for x in m])
        for s, c in self.angles.values():
            for key, x in (("sin", s), ("cos", c)):
                if x in self.used:
                    tally[key] = tally.get(key, 0) + 1
        return tally

    def evaluate(self, values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Numbers: ``values`` maps each input array the program uses to an (N, k) array; returns each
        output as (N, rows, cols). A plain interpreter over the steps (numpy, no generated code)."""
        count = next(iter(values.values())).shape[0]
        env: dict[sp.Basic, np.ndarray] = {}
        for name, syms in self.inputs.items():
            if name in values:
                arr = np.asarray(values[name], dtype=float)
                env.update({s: arr[:, k] for k, s in enumerate(syms)})
        if self.angles:
            q = np.asarray(values["q"], dtype=float)
            for i, (s, c) in self.angles.items():
                env[s], env[c] = np.sin(q[:, i]), np.cos(q[:, i])
        for sym, e in self.steps:
            env[sym] = _numeric(e, env, count)
        out = {}
        for name, m in self.outputs.items():
            flat = [_numeric(x, env, count) for x in m]
            out[name] = np.stack(flat, axis=1).reshape(count, m.rows, m.cols)
        return out


def _numeric(e: sp.Expr, env: dict, count: int) -> np.ndarray:
    hit = env.get(e)
    if hit is not None:
        return hit
    if e.is_Number:
        return np.full(count, float(e))
    if e.is_Add:
        return sum((_numeric(x, env, count) for x in e.args[1:]), _numeric(e.args[0], env, count))
    if e.is_Mul:
        out = _numeric(e.args[0], env, count)
        for x in e.args[1:]:
            out = out * _numeric(x, env, count)
        return out
    if e.is_Pow and e.exp.is_Integer:
        return _numeric(e.base, env, count) ** int(e.exp)
    if isinstance(e, sp.Symbol):
        raise KeyError(f"input {e} has no value")
    raise NotImplementedError(f"cannot evaluate {type(e).__name__}: {e}")


class Tape:
    def __init__(self) -> None:
        self.inputs: dict[str, list[sp.Symbol]] = {}
        self.angles: dict[int, tuple[sp.Symbol, sp.Symbol]] = {}
        self.steps: list[tuple[sp.Symbol, sp.Expr]] = []
        self.outputs: dict[str, sp.Matrix] = {}
        self.keep: frozenset[sp.Symbol] = frozenset()
        self._memo: dict[sp.Expr, sp.Expr] = {}

    # --- inputs -------------------------------------------------------------------------------
    def array(self, name: str, size: int) -> list[sp.Symbol]:
        """The input array ``name`` (created on first use; a second call must give the same size)."""
        if name in self.inputs:
            if len(self.inputs[name]) != size:
                raise ValueError(f"input array {name} has {len(self.inputs[name])} entries, not {size}")
            return self.inputs[name]
        self.inputs[name] = [sp.Symbol(f"{name}[{k}]", real=True) for k in range(size)]
        return self.inputs[name]

    def angle(self, i: int) -> tuple[sp.Symbol, sp.Symbol]:
        """sin(q[i]) and cos(q[i]) as inputs (the printers compute each pair once)."""
        if i not in self.angles:
            self.angles[i] = (sp.Symbol(f"s{i}", real=True), sp.Symbol(f"c{i}", real=True))
        return self.angles[i]

    # --- assignments --------------------------------------------------------------------------
    def let(self, e: sp.Expr | float) -> sp.Expr:
        """``e`` as an atom of the tape (a number, an input, or the symbol of an assignment)."""
        e = sp.sympify(e)
        if self.keep and e.free_symbols & self.keep:
            return self._let_polynomial(e)
        return self._let(e)

    def _let(self, e: sp.Expr) -> sp.Expr:
        if _is_cheap(e):
            return number(e) if e.is_Number else e
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        neg = -e
        hit = self._memo.get(neg)
        if hit is not None:
            return -hit
        sym = sp.Symbol(f"t{len(self.steps)}", real=True)
        self.steps.append((sym, e))
        self._memo[e] = sym
        return sym

    def _let_polynomial(self, e: sp.Expr) -> sp.Expr:
        parts: dict[sp.Expr, sp.Expr] = {}
        for term in sp.Add.make_args(sp.expand(e)):
            coeff, mono = term.as_independent(*self.keep, as_Add=False)
            parts[mono] = parts.get(mono, sp.Integer(0)) + coeff
        return sp.Add(*[mono * self._let(c) for mono, c in parts.items()])

    def dot(self, a: Iterable[sp.Expr], b: Iterable[sp.Expr]) -> sp.Expr:
        return self.let(sp.Add(*[x * y for x, y in zip(a, b)]))

    # --- outputs ------------------------------------------------------------------------------
    def output(self, name: str, rows: list[list[sp.Expr]] | sp.Matrix) -> sp.Matrix:
        m = sp.Matrix(rows)
        if self.keep:
            bad = [x for x in m if sp.sympify(x).free_symbols & self.keep]
            if bad:
                raise ValueError(f"output {name} is a polynomial in kept symbols: {bad[0]}")
        self.outputs[name] = m.applyfunc(self.let)
        return self.outputs[name]

    def program(self, names: Iterable[str]) -> Program:
        """The steps the outputs ``names`` need, in tape order."""
        names = list(names)
        outputs = {n: self.outputs[n] for n in names}
        needed: set[sp.Basic] = set()
        for m in outputs.values():
            for x in m:
                needed |= sp.sympify(x).free_symbols
        kept = []
        for sym, e in reversed(self.steps):
            if sym in needed:
                kept.append((sym, e))
                needed |= e.free_symbols
        kept.reverse()
        angles = {i: sc for i, sc in self.angles.items() if sc[0] in needed or sc[1] in needed}
        inputs = {s for syms in self.inputs.values() for s in syms}
        inputs |= {x for sc in angles.values() for x in sc}
        return Program(kept, outputs, self.inputs, angles, needed & inputs)
