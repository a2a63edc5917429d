"""The derivation notebooks are the documentation: each must run top to bottom without an error.

Every notebook ends with assertions that tie what it shows to the generated code, so a notebook
that executes cleanly is also a check that the documentation and ``generated/`` agree. Each cell
has the same time limit as in ``make docs``.
"""

from __future__ import annotations

import re

import pytest
from coopgen_derive.notebooks.build import CELL_TIMEOUT, execute, notebook_paths

NOTEBOOKS = notebook_paths()


def test_notebooks_exist() -> None:
    assert NOTEBOOKS, "no notebooks found in derivation/notebooks"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path) -> None:
    nb = execute(path, timeout=CELL_TIMEOUT)
    errors = [
        out
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.get("outputs", [])
        if out.get("output_type") == "error"
    ]
    assert not errors, f"{path.name}: a cell produced an error output: {errors[0].get('ename')}"
    assert any(cell.cell_type == "code" and "assert" in cell.source for cell in nb.cells[-3:]), (
        f"{path.name}: the notebook must end with assertions against the generated code"
    )
    # The page renders offline: every formula is MathML, nothing is loaded from the network.
    from coopgen_derive.notebooks.offline import offline_html

    page, failed = offline_html(nb)
    assert not failed, f"{path.name}: formulas latex2mathml cannot read: {failed[:3]}"
    assert not re.findall(r'(?:src|href)="(?:https?:)?//', page) and "mathjax" not in page.lower()
    assert (
        page.count("<math")
        >= sum(cell.source.count("$") // 2 for cell in nb.cells if cell.cell_type == "markdown") // 2
    )


def test_formulas_become_mathml_outside_code_only():
    from coopgen_derive.notebooks.offline import offline_html
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

    nb = new_notebook()
    nb.cells.append(
        new_markdown_cell(r"mass $m_2$, $$H = \begin{bmatrix} a & b \\ c & d\end{bmatrix}$$, `$x$`")
    )
    cell = new_code_cell("x = '$y$'")
    latex = r"$\displaystyle \left[\begin{matrix}\dot{q}_{1} & \frac{\pi_{5}}{2}\end{matrix}\right]$"
    cell.outputs = [new_output("display_data", data={"text/latex": latex, "text/plain": "x"})]
    nb.cells.append(cell)
    page, failed = offline_html(nb)
    assert not failed and page.count("<math") == 3
    assert "<mfrac>" in page and "<mtable>" in page and "<code>$x$</code>" in page
    _, failed = offline_html(new_notebook(cells=[new_markdown_cell(r"$\notacommand{x}$")]))
    assert failed == [r"\notacommand{x}"]


def test_tidy_rewrites_exactly_and_vanishes_decides_identities() -> None:
    """The notebooks' display rewrite must keep expressions equal, and the exact zero test must
    tell an identity from a non-identity (the notebooks' symbolic checks rest on it)."""
    import numpy as np
    import sympy as sp
    from coopgen_derive.notebooks.render import latex, tidy, vanishes

    q = list(sp.symbols("q1:4", real=True))
    p = sp.Symbol("p", real=True)
    c2, s2, c23, s23 = sp.cos(q[1]), sp.sin(q[1]), sp.cos(q[1] + q[2]), sp.sin(q[1] + q[2])
    # A product of joint-angle factors that is p * (cos q2 cos(q2 + q3))^2 written the long way.
    raw = p * sp.expand((c2 * (sp.cos(q[1]) * sp.cos(q[2]) - sp.sin(q[1]) * sp.sin(q[2]))) ** 2)
    short = tidy(raw, q)
    assert sp.count_ops(short) < sp.count_ops(raw)
    f_raw, f_short = (sp.lambdify([*q, p], e) for e in (raw, short))
    for x in np.random.default_rng(0).uniform(-3, 3, (20, 4)):
        assert abs(f_raw(*x) - f_short(*x)) < 1e-12
    assert latex(short, q) == r"p c_{2}^{2} c_{23}^{2}"
    assert vanishes(s23 - (s2 * sp.cos(q[2]) + c2 * sp.sin(q[2])), q)
    assert vanishes(sp.Matrix([s2**2 + c2**2 - 1, c23**2 + s23**2 - 1]), q)
    assert not vanishes(s23 - s2 * sp.cos(q[2]), q)
    assert not vanishes(sp.Matrix([0, p * (s2**2 - c2**2)]), q)


def test_build_rejects_an_unknown_notebook(capsys) -> None:
    from coopgen_derive.notebooks.build import main

    assert main(["--out", "/nonexistent/never-written", "no_such_notebook"]) == 2
    assert "no_such_notebook" in capsys.readouterr().err
