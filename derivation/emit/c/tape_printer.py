"""A tape program as a C99 function: one ``const double`` per step, in the tape's order, then the
outputs (row-major). sin and cos of each joint angle the program reads are computed once, next to
each other (compilers join the pair into one sincos call); small integer powers are products.

    k = c_kernel(forms.program("H"), "mass_matrix", ["q", "pi"])
    k.source()   # static void mass_matrix(const double *q, const double *pi, double *H) { ... }

With ``trig="arrays"`` the function reads s[i] and c[i] from two leading parameters instead (the
calling convention of the kernels in ``kernels.py``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from ...derive.tape import Program
from .printer import KernelPrinter, c_double, ops_summary, wrap_declaration


class TapePrinter(KernelPrinter):
    """Numbers as the shortest decimal of their double (a rational 333/1000 as 0.333)."""

    def _print_Float(self, expr: sp.Float) -> str:
        return c_double(float(expr))

    def _print_Rational(self, expr: sp.Rational) -> str:
        return c_double(float(expr))

    def _print_Integer(self, expr: sp.Integer) -> str:
        return c_double(float(expr))

    def parenthesize(self, item, level, strict=False) -> str:  # type: ignore[no-untyped-def]
        # a non-negative number prints as one token: 0.088*x, not (0.088)*x
        if isinstance(item, sp.Number) and item >= 0:
            return self._print(item)
        return super().parenthesize(item, level, strict)


@dataclass
class CKernel:
    name: str
    params: list[str]  # the C parameter declarations, in order
    body: list[str]
    ops: dict[str, int]

    @property
    def summary(self) -> str:
        return ops_summary(self.ops)

    def source(self, storage: str = "static ") -> str:
        head = wrap_declaration(f"{storage}void {self.name}", self.params)
        return head + "\n{\n" + "".join(f"    {line}\n" for line in self.body) + "}\n"


def c_kernel(
    program: Program,
    name: str,
    inputs: Sequence[str],
    outputs: Sequence[str] | None = None,
    trig: str = "compute",
    fuse: int = 100,
) -> CKernel:
    """C for ``program``: parameters ``const double *<input>`` for each input array, then
    ``double *<output>`` for each output (default: all of the program's, in its order). ``fuse``
    is the length up to which a right-hand side takes in the steps it alone reads (0: one line
    per step)."""
    if trig not in ("compute", "arrays"):
        raise ValueError(f"trig must be 'compute' or 'arrays', not {trig!r}")
    outputs = list(outputs if outputs is not None else program.outputs)
    clash = set(inputs) & set(outputs)
    if clash:
        raise ValueError(f"{name}: {sorted(clash)[0]} is both an input and an output")
    names: dict[sp.Symbol, str] = {}
    for a in inputs:
        for k, s in enumerate(program.inputs[a]):
            names[s] = f"{a}[{k}]"
    trig_symbols = {x for sc in program.angles.values() for x in sc}
    missing = sorted(str(s) for s in program.used - trig_symbols if s not in names)
    if missing:
        raise ValueError(
            f"{name}: the program reads {missing[0]}, which is not among the inputs {list(inputs)}"
        )
    body: list[str] = []
    for i, (s, c) in sorted(program.angles.items()):
        if trig == "compute":
            names[s], names[c] = f"s{i}", f"c{i}"
            pair = [
                f"{x}{i} = {f}(q[{i}])"
                for x, f, sym in (("s", "sin", s), ("c", "cos", c))
                if sym in program.used
            ]
            body.append("const double " + ", ".join(pair) + ";")
        else:
            names[s], names[c] = f"s[{i}]", f"c[{i}]"
    if program.angles and "q" not in inputs and trig == "compute":
        raise ValueError(f"{name}: the program reads sin/cos of q, so 'q' must be an input")
    body += _Lines(program, outputs, names, fuse).lines
    params = ["const double *s", "const double *c"] if trig == "arrays" else []
    params += [f"const double *{a}" for a in inputs] + [f"double *{o}" for o in outputs]
    read = {a for a in inputs if set(program.inputs[a]) & program.used}
    if program.angles and trig == "compute":
        read.add("q")
    elif program.angles:
        read |= {
            x for x, k in (("s", 0), ("c", 1)) if any(sc[k] in program.used for sc in program.angles.values())
        }
    unused = [p.split("*")[1] for p in params if p.startswith("const") and p.split("*")[1] not in read]
    body = [f"(void){u};" for u in unused] + body
    return CKernel(name, params, body, program.ops())


def _occurrences(e: sp.Expr) -> Counter[sp.Basic]:
    """How often each symbol is printed in ``e`` (x**3 prints x three times)."""
    out: Counter[sp.Basic] = Counter()
    for node in sp.preorder_traversal(e):
        if isinstance(node, sp.Symbol):
            out[node] += 1
        elif node.is_Pow and isinstance(node.base, sp.Symbol) and node.exp.is_Integer:
            out[node.base] += abs(int(node.exp)) - 1
    return out


class _Lines:
    """The statements of a kernel. With ``fuse``, a step read once is written into the expression
    that reads it (in parentheses) while that line stays short; it is printed as its own
    ``const double`` only where the reader's line would grow too long. Either way the arithmetic is
    the tape's: fusing changes lines, not operations."""

    def __init__(self, program: Program, outputs: Sequence[str], names: dict, fuse: int):
        self.names = dict(names)
        self.printer = TapePrinter(self.names)
        self.limit = fuse
        self.count = 0
        self.lines: list[str] = []
        uses: Counter[sp.Basic] = Counter()
        for _, e in program.steps:
            uses.update(_occurrences(e))
        entries = [(o, k, sp.sympify(x)) for o in outputs for k, x in enumerate(program.outputs[o])]
        for _, _, x in entries:
            uses.update(_occurrences(x))
        value = dict(program.steps)
        self.pending: dict[sp.Symbol, sp.Expr] = {}
        direct = {x for _, _, x in entries if x in value and uses[x] == 1}
        for sym, e in program.steps:
            if sym in direct:
                continue
            text = self.render(e)
            if fuse and uses[sym] == 1:
                self.pending[sym] = e
                self.names[sym] = f"({text})"
            else:
                self.emit(sym, text)
        zeros: list[str] = []
        for o, k, x in entries:
            if x == 0:
                zeros.append(f"{o}[{k}]")
            else:
                self.lines.append(f"{o}[{k}] = {self.render(value[x] if x in direct else x)};")
        self.lines += _zero_lines(zeros)

    def emit(self, sym: sp.Symbol, text: str) -> None:
        self.names[sym] = f"t{self.count}"
        self.lines.append(f"const double t{self.count} = {text};")
        self.count += 1

    def render(self, e: sp.Expr) -> str:
        """``e`` printed, its pending operands inlined; the longest are materialised first while
        the text is longer than the limit."""
        while True:
            text = self.printer.doprint(e)
            inlined = [s for s in e.free_symbols if s in self.pending]
            if len(text) <= self.limit or not inlined:
                return text
            widest = max(inlined, key=lambda s: (len(self.names[s]), str(s)))
            self.emit(widest, self.names[widest][1:-1])
            del self.pending[widest]


def _zero_lines(targets: list[str], width: int = 96) -> list[str]:
    """``a[0] = a[1] = ... = 0.0;`` in lines of at most about ``width`` characters."""
    lines, line = [], ""
    for x in targets:
        if line and len(line) + len(x) + 10 > width:
            lines.append(line + "0.0;")
            line = ""
        line += f"{x} = "
    if line:
        lines.append(line + "0.0;")
    return lines


def c_source(kernels: Sequence[CKernel], storage: str = "") -> str:
    """A translation unit of the kernels (with ``storage=""`` they are external functions)."""
    return "#include <math.h>\n\n" + "\n".join(k.source(storage) for k in kernels)
