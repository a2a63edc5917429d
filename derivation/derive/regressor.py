"""The Slotine-Li regressor Y(q, q', v, a) with Y pi = H a + C v + G, and base parameters.

H and G are first written as sums pi_k H_k and pi_k G_k; column k of Y is then
H_k a + C(H_k) v + G_k, so Y is linear in pi by construction and C(H_k) inherits the Christoffel
form. Two parameterisations are supported:

* standard: the ten inertial parameters of every link (the default);
* named: a description's ``[parameters]`` gives each pi_k as a polynomial in its named quantities
  (``pi3 = m3*l2**2``). The dynamics are expanded as polynomials in those quantities and matched
  monomial by monomial, exactly; a term no parameter covers is an error, not a silent drop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..describe.arm import ArmDescription
from ..describe.fields import DescriptionError
from .dynamics import StandardDynamics, christoffel_matrix, standard_values


@dataclass
class LinearModel:
    """H = sum pi_k H_k, G = sum pi_k G_k over the named parameter vector pi."""

    q: list[sp.Symbol]
    param_names: list[str]
    H_k: list[sp.Matrix]
    G_k: list[sp.Matrix]
    nominal: list[float]

    @property
    def n(self) -> int:
        return len(self.q)

    def pi_symbols(self) -> list[sp.Symbol]:
        return [sp.Symbol(f"pi_{k + 1}", real=True) for k in range(len(self.param_names))]

    def H(self, pi: list[sp.Expr]) -> sp.Matrix:
        return sum((p * hk for p, hk in zip(pi, self.H_k)), sp.zeros(self.n, self.n))

    def G(self, pi: list[sp.Expr]) -> sp.Matrix:
        return sum((p * gk for p, gk in zip(pi, self.G_k)), sp.zeros(self.n, 1))


def rate_symbols(n: int) -> tuple[list[sp.Symbol], list[sp.Symbol], list[sp.Symbol]]:
    qd = list(sp.symbols(f"qd1:{n + 1}", real=True))
    v = list(sp.symbols(f"v1:{n + 1}", real=True))
    a = list(sp.symbols(f"a1:{n + 1}", real=True))
    return qd, v, a


def regressor(model: LinearModel, qd: list[sp.Symbol], v: list[sp.Symbol], a: list[sp.Symbol]) -> sp.Matrix:
    cols = []
    for hk, gk in zip(model.H_k, model.G_k):
        ck = christoffel_matrix(hk, model.q, qd)
        cols.append(hk * sp.Matrix(a) + ck * sp.Matrix(v) + gk)
    return sp.Matrix.hstack(*cols)


def linear_model(desc: ArmDescription, dyn: StandardDynamics) -> LinearModel:
    values = standard_values(desc)
    if desc.parameterization.expressions is None:
        return _standard_model(desc, dyn, values)
    return _named_model(desc, dyn, values)


def _standard_model(desc: ArmDescription, dyn: StandardDynamics, values) -> LinearModel:
    geometry = desc.quantities
    G = dyn.G.subs(geometry)
    flat = [p for link in dyn.params for p in link]
    zero = {p: 0 for p in flat}
    H_k = [dyn.H_parts[p].subs(geometry) for p in flat]
    G_k = [G.diff(p).subs(zero) for p in flat]
    nominal = [float(sp.sympify(v).subs(geometry)) for link in values for v in link]
    return LinearModel(dyn.q, list(desc.parameterization.names), H_k, G_k, nominal)


def monomials(expr: sp.Expr, quantities: set[sp.Symbol]) -> dict[sp.Expr, sp.Expr]:
    """expr as {monomial in the quantities: coefficient free of them}."""
    out: dict[sp.Expr, sp.Expr] = {}
    for term in sp.Add.make_args(sp.expand(expr)):
        if term == 0:
            continue
        coeff, mono = term.as_independent(*quantities, as_Add=False)
        out[mono] = out.get(mono, 0) + coeff
    return out


def _named_model(desc: ArmDescription, dyn: StandardDynamics, values) -> LinearModel:
    quantities = set(desc.quantities)
    exprs = desc.parameterization.expressions
    names = desc.parameterization.names
    assert exprs is not None
    subs = {p: v for link_p, link_v in zip(dyn.params, values) for p, v in zip(link_p, link_v)}

    pi_monos = [monomials(e, quantities) for e in exprs]
    for name, monos in zip(names, pi_monos):
        bad = [m for m, c in monos.items() if not c.is_number]
        if bad:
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
    left_inverse = (A.T * A).inv() * A.T

    def split(entry: sp.Expr, where: str) -> list[sp.Expr]:
        monos = monomials(entry.subs(subs), quantities)
        uncovered = [m for m in monos if m not in basis and sp.expand(monos[m]) != 0]
        if uncovered:
            m = uncovered[0]
            raise DescriptionError(
                f"{desc.path}: field 'parameters.expressions': {where} contains the term "
                f"{m} * ({monos[m]}), which no parameter covers"
            )
        b = sp.Matrix([monos.get(m, 0) for m in basis])
        x = left_inverse * b
        _check_consistent(desc, A * x - b, dyn.q, where)
        return list(x)

    n = len(dyn.q)
    H_k = [sp.zeros(n, n) for _ in names]
    G_k = [sp.zeros(n, 1) for _ in names]
    G = dyn.G
    for i in range(n):
        for j in range(i, n):
            for k, x in enumerate(split(dyn.H[i, j], f"H[{i + 1},{j + 1}]")):
                H_k[k][i, j] = H_k[k][j, i] = x
        for k, x in enumerate(split(G[i], f"G[{i + 1}]")):
            G_k[k][i] = x
    nominal = [float(e.subs(desc.quantities)) for e in exprs]
    return LinearModel(dyn.q, list(names), H_k, G_k, nominal)


def _check_consistent(desc: ArmDescription, residual: sp.Matrix, q: list[sp.Symbol], where: str) -> None:
    """The monomial match is exact only if the residual vanishes identically; test it at random q."""
    rng = np.random.default_rng(0)
    f = sp.lambdify(q, residual, "numpy")
    for _ in range(5):
        r = np.asarray(f(*rng.uniform(-np.pi, np.pi, len(q))), dtype=float)
        if np.max(np.abs(r)) > 1e-9:
            raise DescriptionError(
                f"{desc.path}: field 'parameters.expressions': {where} cannot be written in these "
                f"parameters (residual {np.max(np.abs(r)):.3g})"
            )
