"""The recursive forms are the Lagrangian derivation's matrices, symbolically.

Both sides are mapped into one polynomial ring in s_i = sin q_i, c_i = cos q_i, the rates and the
parameters, and reduced modulo s_i^2 + c_i^2 - 1 (a Groebner basis: the leading terms s_i^2 are
coprime), which is a normal form: two polynomials in sin and cos are equal as functions exactly when
their reductions are. The tape is evaluated step by step in the ring (never expanded as sympy
expressions), the derivation's matrices are converted term by term.

paper-arm and planar-2link are exact decimals throughout, so the difference must be exactly zero.
general-3dof turns a joint frame by a roll-pitch-yaw that is not a multiple of 90 degrees, whose
cosines both sides hold as the same 53-bit floats but combine in different orders; there every
coefficient of the difference must be below 1e-12 of the largest coefficient.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest
import sympy as sp
from coopgen_derive.derive.recursive import recursive_forms
from coopgen_derive.derive.system import derive_arm
from coopgen_derive.describe.arm import load_arm

MODELS = Path(__file__).resolve().parent.parent / "derivation" / "models"
EXACT = ["paper-arm", "planar-2link"]


@cache
def systems(name: str):
    desc = load_arm(MODELS / f"{name}.toml")
    return derive_arm(desc, lagrangian=True), recursive_forms(desc)


class Ring:
    """The polynomial ring of one comparison, and conversion into it."""

    def __init__(self, forms, names: list[str], domain):
        prog = forms.program(*names)
        self.program = prog
        gens: list[sp.Symbol] = []
        for i in range(forms.n):
            gens += list(forms.tape.angle(i))
        gens += sorted((s for syms in forms.tape.inputs.values() for s in syms), key=str)
        self.R, *G = sp.ring(gens, domain, order=sp.lex)
        self.env: dict[sp.Basic, object] = dict(zip(gens, G))
        self.ideal = [
            self.env[s] ** 2 + self.env[c] ** 2 - 1 for s, c in (forms.tape.angle(i) for i in range(forms.n))
        ]
        for sym, e in prog.steps:
            self.env[sym] = self.convert(e).rem(self.ideal)

    def convert(self, e: sp.Expr):
        hit = self.env.get(e)
        if hit is not None:
            return hit
        if e.is_Number:
            return self.R(e)
        if e.is_Add:
            out = self.R.zero
            for x in e.args:
                out += self.convert(x)
            return out
        if e.is_Mul:
            out = self.R.one
            for x in e.args:
                out *= self.convert(x)
            return out
        if e.is_Pow and e.exp.is_Integer and e.exp > 0:
            return self.convert(e.base) ** int(e.exp)
        raise ValueError(f"not a polynomial: {e}")

    def ours(self, name: str) -> list:
        return [self.convert(sp.sympify(x)).rem(self.ideal) for x in self.program.outputs[name]]


def oracle_map(sys_, forms) -> dict[sp.Basic, sp.Symbol]:
    """The derivation's symbols (sin(q1), qd1, pi_1, ...) -> the tape's inputs."""
    out: dict[sp.Basic, sp.Symbol] = {}
    for i, q in enumerate(sys_.q):
        s, c = forms.tape.angle(i)
        out[sp.sin(q)], out[sp.cos(q)] = s, c
    for arr, syms in (("qd", sys_.qd), ("v", sys_.v), ("a", sys_.a), ("pi", sys_.pi)):
        for k, s in enumerate(syms):
            out[s] = forms.tape.inputs[arr][k]
    return out


PAIRS = {
    "H": lambda s: s.H,
    "C": lambda s: s.C,
    "G": lambda s: s.G,
    "Y": lambda s: s.Y,
    "p": lambda s: s.tool_position,
    "J": lambda s: s.tool_jacobian,  # the 3 x n point Jacobian: the top rows of ours
}


@pytest.mark.parametrize("name", ["paper-arm", "planar-2link", "general-3dof"])
@pytest.mark.parametrize("output", list(PAIRS))
def test_recursive_forms_equal_the_lagrangian_derivation(name, output):
    sys_, forms = systems(name)
    ring = Ring(forms, [output], sp.QQ if name in EXACT else sp.RR)
    sub = oracle_map(sys_, forms)
    ours = ring.ours(output)
    theirs_matrix = PAIRS[output](sys_)
    theirs = [ring.convert(sp.sympify(x).xreplace(sub)).rem(ring.ideal) for x in theirs_matrix]
    ours = ours[: len(theirs)]  # J: the point Jacobian is the top three rows
    assert len(theirs) == theirs_matrix.rows * theirs_matrix.cols
    assert any(t != 0 for t in theirs), "a comparison of zeros proves nothing"
    if name in EXACT:
        bad = [k for k, (a, b) in enumerate(zip(ours, theirs)) if a != b]
        assert not bad, f"{output}[{bad[0]}] differs: {ours[bad[0]] - theirs[bad[0]]}"
    else:
        scale = max(abs(float(c)) for t in theirs for c in t.values())
        worst = max((abs(float(c)) for a, b in zip(ours, theirs) for c in (a - b).values()), default=0.0)
        print(f"\n{name} {output}: largest coefficient of the difference {worst:.2e} (scale {scale:.2e})")
        assert worst <= 1e-12 * scale


def test_a_wrong_form_is_told_apart():
    """The comparison can fail: a C with one entry perturbed by 1e-9 is not the derivation's."""
    sys_, forms = systems("planar-2link")
    ring = Ring(forms, ["C"], sp.QQ)
    sub = oracle_map(sys_, forms)
    ours = ring.ours("C")
    theirs = [ring.convert(sp.sympify(x).xreplace(sub)).rem(ring.ideal) for x in sys_.C]
    theirs[1] = theirs[1] + ring.R(sp.Rational(1, 10**9)) * ring.env[forms.tape.inputs["qd"][0]]
    assert any(a != b for a, b in zip(ours, theirs))
