"""The expression grammar (derivation/describe/expressions.py) and the names pattern
(names.py): what they build, and each limit at its edge."""

from __future__ import annotations

from pathlib import Path

import pytest


# --- the expression grammar --------------------------------------------------------------------
def test_the_grammar_builds_exact_sympy_expressions():
    import sympy as sp
    from coopgen_derive.describe.expressions import parse_expression

    m, L = sp.symbols("m l", real=True)
    q = {m: sp.Integer(2), L: sp.Rational(2, 5)}
    cases = {
        "m*l**2/12": m * L**2 / 12,
        "-m + +l": -m + L,
        "0.15*m": sp.Rational(3, 20) * m,
        "1.5e-3": sp.Rational(3, 2000),
        "sqrt(m)*l**(1/2)": sp.sqrt(m) * sp.sqrt(L),
        "l**-8": L**-8,
        "sin(l) + cos(pi/2) + tan(l) + atan2(l, m)": sp.sin(L) + sp.tan(L) + sp.atan2(L, m),
        "2*(m*l**2 + m)": 2 * m * L**2 + 2 * m,
        "(m + l)**4": (m + L) ** 4,
    }
    for text, expected in cases.items():
        assert parse_expression(text, q) == expected, text


@pytest.mark.parametrize(
    "text, why",
    [
        ("l**8", None),
        ("l**9", "exponent 9 not allowed"),
        ("l**-8", None),
        ("l**(1/3)", "exponent 1/3 not allowed"),
        ("l**0.5", None),
        ("(l**4)**4", None),
        ("(l**4)**4*l", "degree 17, more than 16"),
        ("(m + l + 1)**3 + (m + l)**3", None),  # 10 + 4 terms
        ("(m + l + 1 + m*l)**3", None),  # 20 terms
        ("(m + l + 1 + m*l + 2*m)**3", "35 terms multiplied out, more than 32"),
        ("m" + " " * 255, None),
        ("m" + " " * 256, "longer than 256 characters"),
        ("1e12 * 1", None),
        ("1e12 * 1.5", "beyond +-1e+12"),
        ("m/(m - 2)", "division by zero"),
        ("sqrt(l - 1)", "square root of a negative value"),
        ("(l - 1)**0.5", "square root of a negative value"),
        ("atan2(0, 0)", "not a finite real number"),
        ("0.1234567890123456789012345678901234567890", "bits as an exact fraction"),
        ("sin", "sin is a function"),
        ("cos(l, m)", "cos takes 1 argument"),
        ("x", "unknown quantity x"),
        ("m > l", "comparisons not allowed"),
        ("m and l", "and/or not allowed"),
        ("{m: l}", "dicts not allowed"),
        ("(m, l)", "tuples not allowed"),
        ("m @ l", "operator MatMult not allowed"),
        ("m % l", "operator Mod not allowed"),
        ("~m", "'~m' not allowed"),
        ("1_000", "not a decimal number"),
        ("0b11", "not a decimal number"),
        ("1j", "not a decimal number"),
        ("b'1'", "not a decimal number"),
        ("(m", "'(' was never closed"),
        ("", "empty"),
    ],
)
def test_the_grammar_limits(text, why):
    import sympy as sp
    from coopgen_derive.describe.expressions import ExpressionError, parse_expression

    m, L = sp.symbols("m l", real=True)
    q = {m: sp.Integer(2), L: sp.Rational(2, 5)}
    if why is None:
        parse_expression(text, q)
        return
    with pytest.raises(ExpressionError) as err:
        parse_expression(text, q)
    assert why in str(err.value), str(err.value)


def test_the_grammar_never_evaluates():
    """No sympy.parse_expr or eval is left in the derivation's description reading."""
    import re

    derivation = Path(__file__).resolve().parent.parent / "derivation"
    evaluating = re.compile(r"\bparse_expr\(|\beval\(|\bexec\(")
    assert [p for p in derivation.rglob("*.py") if evaluating.search(p.read_text())] == []
    # and the description readers do not sympify (which parses a string by eval) at all
    assert [p for p in (derivation / "describe").glob("*.py") if "sympify" in p.read_text()] == []


# --- names ----------------------------------------------------------------------------------
def test_the_names_pattern():
    from coopgen_derive.describe.names import name_problem, quantity_problem

    for ok in ("paper-arm", "general-3dof", "planar-2link", "a" * 64, "x_1-y"):
        assert name_problem(ok, system=True) is None, ok
    for bad in ("Paper", "-a", "a" * 65, "a.b", "a/b", "a b", "1a", "a\n", "a*/", "", 3):
        assert name_problem(bad, system=True) is not None, bad
    for ok in ("m_o", "Ix", "lc3", "theta1", "A", "q", "qd", "pi1", "m1"):
        assert quantity_problem(ok) is None, ok
    for reserved in ("q1", "qd2", "v3", "a1", "pi_1", "m_2", "Izz_1", "pi", "sqrt", "lambda", "None"):
        assert "reserved" in (quantity_problem(reserved) or ""), reserved
