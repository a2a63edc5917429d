"""A named parameterisation's regressor and dynamics from the standard regressor, exactly.

The named parameters are polynomials in the description's quantities (``pi3 = m3*l2**2``), and the
derivation's named regressor is defined by matching monomials in those quantities: a quantity that
places a joint (``l2``) is told apart from the same number elsewhere. With every length substituted
the map can be lost: in the paper arm pi3 = 0.16 m_3 and pi7 = 0.4 m_3 are both multiples of the
standard mass m_3, so no linear map of standard columns separates them (the first acts in H, the
second in G).

So the quantities that place joints stay symbolic in the recursion: the tape keeps them as
polynomial variables (``Tape.keep``), each standard regressor entry is a polynomial in them with tape
coefficients, and

    Y_std(x; lengths) pi_std(quantities) = sum over monomials mu of (quantities)^mu b_mu(x)

is matched against the named parameters' monomials, pi_named = A^T (monomials): the named regressor
row is x = (A^T A)^-1 A^T b, an exact rational linear map of tape values. The map exists when every
monomial of the dynamics is one the parameters cover and A x = b; both are checked numerically at
random states (the residuals are tape values), and a failure is a DescriptionError naming the term.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..describe.arm import ArmDescription
from ..describe.fields import DescriptionError
from .dynamics import standard_values
from .recursions import regressor
from .regressor import monomials
from .spatial import Joint
from .tape import Tape

CHECK_STATES = 8


@dataclass
class NamedMap:
    desc: ArmDescription
    keep: frozenset[sp.Symbol]  # quantities that place joints, kept symbolic
    quantities: set[sp.Symbol]
    standard: list[sp.Expr]  # the 10 n standard parameters as polynomials in the quantities
    basis: list[sp.Expr]  # monomials the named parameters span
    A: sp.Matrix  # basis x parameters: pi_k = sum_mu A[mu, k] mu
    left_inverse: sp.Matrix
    nominal: list[float]

    @classmethod
    def of(cls, desc: ArmDescription) -> NamedMap:
        exprs = desc.parameterization.expressions
        names = desc.parameterization.names
        assert exprs is not None
        quantities = set(desc.quantities)
        keep = frozenset(
            s for link in desc.links for x in link.joint_origin for s in sp.sympify(x).free_symbols
        )
        pi_monos = [monomials(e, quantities) for e in exprs]
        for name, monos in zip(names, pi_monos):
            if any(not c.is_number for c in monos.values()):
                raise DescriptionError(
                    f"{desc.path}: field 'parameters.expressions.{name}' is not a polynomial in quantities"
                )
        basis = sorted({m for monos in pi_monos for m in monos}, key=sp.default_sort_key)
        A = sp.Matrix([[monos.get(m, 0) for monos in pi_monos] for m in basis])
        if A.rank() < len(names):
            raise DescriptionError(
                f"{desc.path}: field 'parameters.expressions' = {[str(e) for e in exprs]}: "
                "the parameters are linearly dependent polynomials"
            )
        standard = [x for link in standard_values(desc) for x in link]
        nominal = [float(sp.sympify(e).subs(desc.quantities)) for e in exprs]
        return cls(desc, keep, quantities, standard, basis, A, (A.T * A).inv() * A.T, nominal)

    @contextmanager
    def keeping(self, t: Tape) -> Iterator[None]:
        before = t.keep
        t.keep = self.keep
        try:
            yield
        finally:
            t.keep = before

    def rows(
        self, t: Tape, joints: Sequence[Joint], qd, v, a, g
    ) -> tuple[list[list[sp.Expr]], list[tuple[str, sp.Expr]]]:
        """The named regressor's rows at (qd, v, a), and the residuals that must vanish for the map
        to hold (labelled for the error message)."""
        with self.keeping(t):
            Y = regressor(t, joints, qd, v, a, g)
        where = set(self.basis)
        out, checks = [], []
        for i, row in enumerate(Y):
            tau = sp.expand(sp.Add(*[y * p for y, p in zip(row, self.standard) if y != 0]))
            monos = monomials(tau, self.quantities)
            for m, c in monos.items():
                if m not in where and c != 0:
                    checks.append((f"row {i + 1} of the regressor contains the term {m} * (...)", c))
            b = sp.Matrix([monos.get(m, 0) for m in self.basis])
            x = self.left_inverse * b
            for m, r in zip(self.basis, self.A * x - b):
                r = sp.expand(r)
                if r != 0:
                    checks.append((f"row {i + 1} of the regressor: the term in {m}", r))
            out.append([t.let(sp.expand(xk)) for xk in x])
        return out, checks


def check_map(nm: NamedMap, t: Tape, checks: list[tuple[str, sp.Expr]], seed: int = 0) -> None:
    """Each residual must vanish at random states (it is a polynomial in sin, cos and the rates)."""
    if not checks:
        return
    t.output("__named_check", [[c] for _, c in checks])
    prog = t.program(["__named_check"])
    del t.outputs["__named_check"]
    rng = np.random.default_rng(seed)
    values = {k: rng.uniform(-np.pi, np.pi, (CHECK_STATES, len(s))) for k, s in t.inputs.items()}
    r = np.abs(prog.evaluate(values)["__named_check"][:, :, 0]).max(axis=0)
    bad = np.flatnonzero(r > 1e-9)
    if bad.size:
        label = checks[int(bad[0])][0]
        raise DescriptionError(
            f"{nm.desc.path}: field 'parameters.expressions': {label}, which no parameter covers "
            f"(residual {r[bad[0]]:.3g})"
        )


def named_dynamics(
    t: Tape, nm: NamedMap, joints: Sequence[Joint], qd, v, a, qdd, g, pi: Sequence[sp.Expr]
) -> dict[str, list[list[sp.Expr]]]:
    """Y, H, G, h, tau and C of the named parameterisation, each from the named regressor at the
    rates that isolate it (H e_j = Y(q, 0, 0, e_j) pi without gravity, C e_j = Y(q, q', e_j, 0) pi
    without gravity, G = Y(q, 0, 0, 0) pi)."""
    n = len(joints)
    zero = [sp.Integer(0)] * n
    nothing = sp.Integer(0)
    unit = [[sp.Integer(int(k == j)) for k in range(n)] for j in range(n)]
    Y, checks = nm.rows(t, joints, qd, v, a, g)
    check_map(nm, t, checks)

    def torque(qd_, v_, a_, g_) -> list[sp.Expr]:
        rows, _ = nm.rows(t, joints, qd_, v_, a_, g_)
        return [t.dot(r, pi) for r in rows]

    Hcols = [torque(zero, zero, e, nothing) for e in unit]
    Ccols = [torque(qd, e, zero, nothing) for e in unit]
    return {
        "Y": Y,
        "H": [[Hcols[max(i, j)][min(i, j)] for j in range(n)] for i in range(n)],
        "G": [[x] for x in torque(zero, zero, zero, g)],
        "h": [[x] for x in torque(qd, qd, zero, g)],
        "tau": [[x] for x in torque(qd, qd, qdd, g)],
        "C": [[Ccols[j][i] for j in range(n)] for i in range(n)],
    }
