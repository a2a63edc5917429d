"""The other way to print a small program: expand its outputs in s_i, c_i (reduced modulo
s_i^2 + c_i^2 = 1, collected in the rates and parameters) and share subexpressions with sympy's
CSE. For a 2- or 3-joint arm this can need fewer operations than the recursion, because the
expansion cancels what the recursion computes and then subtracts; beyond a few joints the expansion
grows without bound, so it is tried only for programs of at most three joint angles while the
composed expressions stay small.

``shared(program)`` runs sympy's CSE over a program's steps (products that several steps compute
inside their expressions, which the tape's exact-match sharing does not see); ``compact(program)``
returns whichever of the program, its shared form and its expanded form needs fewest operations.
"""

from __future__ import annotations

import itertools
import math

import sympy as sp

from ..emit.c.printer import trig_normal_form
from .tape import Program, Tape

# Expanding stops once the expressions of the outputs have more tree nodes than this; it is not
# started when a bound on the expanded terms of some step passes TERM_LIMIT.
NODE_LIMIT = 20000
TERM_LIMIT = 4000
MAX_ANGLES = 3


def _size(e: sp.Expr, budget: int) -> int:
    count = 0
    for _ in sp.preorder_traversal(e):
        count += 1
        if count > budget:
            break
    return count


def _terms(e: sp.Expr, bound: dict[sp.Basic, int]) -> int:
    """An upper bound on the number of terms of ``e`` expanded (no cancellation counted)."""
    if e in bound:
        return bound[e]
    if e.is_Add:
        return sum(_terms(x, bound) for x in e.args)
    if e.is_Mul:
        return math.prod(_terms(x, bound) for x in e.args)
    if e.is_Pow and e.exp.is_Integer and e.exp > 0:
        return _terms(e.base, bound) ** int(e.exp)
    return 1


def small(program: Program, limit: int = TERM_LIMIT) -> bool:
    """Whether the program is a polynomial of at most MAX_ANGLES joint angles whose steps, expanded,
    stay under ``limit`` terms by the bound above (cheap: nothing is expanded)."""
    if len(program.angles) > MAX_ANGLES:
        return False
    bound: dict[sp.Basic, int] = {}
    for sym, e in program.steps:
        if any(x.is_Pow and x.exp.is_negative for x in sp.preorder_traversal(e)):
            return False  # a division: the expansion is a rational function
        bound[sym] = _terms(e, bound)
        if bound[sym] > limit:
            return False
    return True


def _composed(program: Program, limit: int) -> list[sp.Expr] | None:
    """The outputs as polynomials in s_i, c_i and the inputs, reduced modulo s_i^2 + c_i^2 = 1."""
    if not small(program):
        return None
    env: dict[sp.Basic, sp.Expr] = {}
    sin = [s for s, _ in program.angles.values()]
    cos = [c for _, c in program.angles.values()]
    for sym, e in program.steps:
        value = sp.expand(e.xreplace(env))
        if _size(value, limit) > limit:
            return None
        env[sym] = value
    flat, total = [], 0
    for m in program.outputs.values():
        for x in m:
            e = sp.sympify(x).xreplace(env)
            e = trig_normal_form(e, sin, cos, []) if sin else sp.expand(e)
            total += _size(e, limit)
            if total > limit:
                return None
            flat.append(e)
    return flat


def _nested(e: sp.Expr, groups: list[list[sp.Symbol]]) -> sp.Expr:
    """``e`` collected in the first group's monomials, each coefficient in the next group's, ..."""
    if not groups or not e.free_symbols & set(groups[0]):
        return sp.collect(e, groups[1]) if len(groups) > 1 else e
    parts = sp.collect(e, groups[0], evaluate=False)
    return sp.Add(*[key * _nested(coeff, groups[1:]) for key, coeff in parts.items()])


def _angle_bases(program: Program, flat: list[sp.Expr]):
    """(prefix, exprs): the outputs in s_i, c_i, and, for each two joints the program reads one after
    the other, in s_i, c_i and the sine and cosine of q_i + q_j (or q_i - q_j), which ``prefix``
    computes from the joints' own: the arm's orientation after two parallel joints is a function of
    the sum alone, so terms that need several products of c_i, c_j are one product of the sum's."""
    yield [], flat
    joints = sorted(program.angles)
    for i, j in zip(joints, joints[1:]):
        (si, ci), (sj, cj) = program.angles[i], program.angles[j]
        for sign in (1, -1):
            S, C = sp.Symbol(f"S{i}_{j}_{sign}", real=True), sp.Symbol(f"C{i}_{j}_{sign}", real=True)
            prefix = [(S, si * cj + sign * ci * sj), (C, ci * cj - sign * si * sj)]
            # q_j = sign (theta - q_i) with theta = q_i + sign q_j
            sub = {cj: C * ci + S * si, sj: sign * (S * ci - C * si)}
            sin = [s for k, (s, _) in program.angles.items() if k != j] + [S]
            cos = [c for k, (_, c) in program.angles.items() if k != j] + [C]
            yield prefix, [trig_normal_form(e.xreplace(sub), sin, cos, []) for e in flat]


def _program(program: Program, flat: list[sp.Expr], prefix: list[tuple[sp.Symbol, sp.Expr]]) -> Program:
    tape = Tape()
    tape.inputs, tape.angles = program.inputs, dict(program.angles)
    rename: dict[sp.Basic, sp.Expr] = {sym: tape.let(e) for sym, e in prefix}
    fresh = sp.numbered_symbols("x", cls=sp.Symbol, real=True)
    replacements, reduced = sp.cse(flat, symbols=fresh, order="canonical", list=True)
    for sym, sub in replacements:
        rename[sym] = tape.let(sub.xreplace(rename))
    k = 0
    for name, m in program.outputs.items():
        entries = [reduced[k + j].xreplace(rename) for j in range(len(m))]
        k += len(m)
        tape.output(name, sp.Matrix(m.rows, m.cols, entries))
    return tape.program(program.outputs)


def expanded(program: Program, limit: int = NODE_LIMIT) -> Program | None:
    """The program's outputs expanded, collected and CSE'd, as a program over the same inputs: the
    cheapest over the trigonometric bases (``_angle_bases``) and the collection orders (nested by
    input array in every order, all arrays at once, or none); None when the expansion would pass
    ``limit`` tree nodes."""
    flat = _composed(program, limit)
    if flat is None:
        return None
    arrays = [[s for s in syms if s in program.used] for syms in program.inputs.values()]
    arrays = [a for a in arrays if a]
    orders = [list(p) for p in itertools.permutations(arrays)] if len(arrays) <= 4 else [arrays]
    best = None
    for prefix, exprs in _angle_bases(program, flat):
        for groups in [*orders, [sum(arrays, [])], []]:
            candidate = _program(program, [_nested(e, groups) for e in exprs], prefix)
            if best is None or cost(candidate) < cost(best):
                best = candidate
    return best


def shared(program: Program) -> Program:
    """The program with sympy's CSE over its steps: a product that several steps compute inside
    their expressions becomes one step, placed before its first use."""
    exprs = [e for _, e in program.steps] + [sp.sympify(x) for m in program.outputs.values() for x in m]
    fresh = sp.numbered_symbols("x", cls=sp.Symbol, real=True)
    replacements, reduced = sp.cse(exprs, symbols=fresh, order="none", list=True)
    pending = dict(replacements)
    tape = Tape()
    tape.inputs, tape.angles = program.inputs, dict(program.angles)
    rename: dict[sp.Basic, sp.Expr] = {}

    def write(e: sp.Expr) -> sp.Expr:
        for sym in sorted(e.free_symbols & pending.keys(), key=str):
            if sym not in rename:
                rename[sym] = write(pending[sym])
        return tape.let(e.xreplace(rename))

    for (sym, _), e in zip(program.steps, reduced):
        rename[sym] = write(e)
    k = len(program.steps)
    for name, m in program.outputs.items():
        tape.output(name, sp.Matrix(m.rows, m.cols, [write(x) for x in reduced[k : k + len(m)]]))
        k += len(m)
    return tape.program(program.outputs)


def cost(program: Program) -> int:
    return sum(program.ops().values())


def compact(program: Program, limit: int = NODE_LIMIT) -> Program:
    """The cheapest of the program as recursed, with CSE over its steps, and expanded."""
    candidates = [program, shared(program)]
    other = expanded(program, limit)
    if other is not None:
        candidates.append(other)
    return min(candidates, key=cost)
