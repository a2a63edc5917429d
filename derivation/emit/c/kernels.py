"""Kernels: the static straight-line C functions a system's public API calls.

A system with sympy matrices goes through sympy's CSE (in the trigonometric normal form when that is
cheaper) and the C99 printer; sin and cos of every joint angle are inputs of the kernels, so each
call computes them once. A system whose dynamics exist only as CasADi SX Functions (a cooperative
chain whose follower arm closes by Newton steps) is printed from CasADi's own instruction list after
CasADi's CSE, one C statement per instruction.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import casadi as ca
import sympy as sp

from coopgen.contract import FUNCTIONS

from ...derive.system import DerivedSystem
from ...derive.tape_compact import compact
from ..casadi.functions import system_functions
from .printer import KernelPrinter, c_double, count_ops, ops_summary, trig_normal_form, wrap_declaration
from .tape_printer import c_kernel

# The matrices a system needs for the sympy form.
SYMPY_FIELDS = (
    "H", "C", "G", "Y", "tool_position", "tool_jacobian", "tool_jdot_qd",
    "tool_rotation", "tool_frame_jacobian", "tool_frame_jdot_qd",
)  # fmt: skip


def form_of(sys: DerivedSystem) -> str:
    """``"recursive"`` for an arm with recursive forms, ``"sympy"`` when every matrix is symbolic,
    else ``"casadi"``."""
    if sys.forms is not None:
        return "recursive"
    ok = all(isinstance(getattr(sys, f, None), sp.MatrixBase) for f in SYMPY_FIELDS)
    return "sympy" if ok else "casadi"


# kernel name -> (inputs, outputs); each kernel is one static function of the source
KERNELS: dict[str, tuple[list[str], list[str]]] = {
    "mass_matrix": (["q", "pi"], ["H"]),
    "coriolis_matrix": (["q", "qd", "pi"], ["C"]),
    "gravity": (["q", "pi"], ["G"]),
    "regressor": (["q", "qd", "v", "a"], ["Y"]),
    "dynamics": (["q", "qd", "pi"], ["H", "h"]),  # h = C(q, q') q' + G(q)
    "tool_position": (["q"], ["p"]),
    "tool_pose": (["q"], ["p", "R"]),
    "tool_jacobian": (["q"], ["J"]),
    "tool_jdot_qd": (["q", "qd"], ["jdot_qd"]),
    "tool_point_jacobian": (["q"], ["Jp"]),
    "tool_point_jdot_qd": (["q", "qd"], ["jpdot_qd"]),
}


@dataclass
class Kernel:
    """One static C function: straight-line code from its array inputs to its outputs."""

    name: str
    inputs: list[str]
    outputs: list[str]
    lines: list[str]
    unused: list[str]  # parameters the body does not read (cast to void)
    trig: list[tuple[str, int]]  # ("s" | "c", joint) the body reads
    ops: dict[str, int]
    variant: str = "as derived"  # or "trig normal form", "casadi", "recursive"
    signature_text: str = ""  # the declaration, where the kernel's printer wrote its own

    @property
    def summary(self) -> str:
        return ops_summary(self.ops)

    @property
    def signature(self) -> str:
        if self.signature_text:
            return self.signature_text
        params = ["const double *s", "const double *c"] + [f"const double *{a}" for a in self.inputs]
        return wrap_declaration(
            f"static void kernel_{self.name}", params + [f"double *{a}" for a in self.outputs]
        )


# Expanding into the normal form costs time that grows with the expanded size: a kernel whose
# derived expressions have more tree nodes than this keeps them as derived (a general 3-DoF arm
# with 30 standard parameters would take minutes and gain nothing).
NORMAL_FORM_LIMIT = 6000


def small_enough(exprs: list[sp.Expr], limit: int) -> bool:
    """Whether the expression trees have at most ``limit`` nodes in all (stops counting there)."""
    count = 0
    for e in exprs:
        for _ in sp.preorder_traversal(e):
            count += 1
            if count > limit:
                return False
    return True


def shared_subexpressions(
    flat: list[sp.Expr], taken: set[sp.Symbol]
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    replacements, reduced = sp.cse(
        flat, symbols=sp.numbered_symbols("x", exclude=taken), order="canonical", list=True
    )
    return replacements, list(reduced)


def sympy_kernel(
    name: str,
    q: list[sp.Symbol],
    inputs: list[tuple[str, list[sp.Symbol]]],
    outputs: list[tuple[str, sp.Matrix]],
) -> Kernel:
    """Straight-line C for ``outputs`` (row-major entries), CSE over all of them together;
    sin(q_i) and cos(q_i) are read from the kernel's ``s[i]`` and ``c[i]``. The expressions are
    used as derived, or in their trigonometric normal form, whichever needs fewer operations."""
    sin = [sp.Symbol(f"__sin{i}") for i in range(len(q))]
    cos = [sp.Symbol(f"__cos{i}") for i in range(len(q))]
    trig: dict[sp.Basic, sp.Symbol] = {}
    names: dict[sp.Symbol, str] = {}
    for i, qi in enumerate(q):
        trig[sp.sin(qi)] = sin[i]
        trig[sp.cos(qi)] = cos[i]
        names[sin[i]] = f"s[{i}]"
        names[cos[i]] = f"c[{i}]"
    collect: list[sp.Symbol] = []
    for arr, syms in inputs:
        if arr != "q":
            collect += syms
        for k, s in enumerate(syms):
            names[s] = f"{arr}[{k}]"
    flat = [sp.sympify(x).xreplace(trig) for _, m in outputs for x in m]
    taken = set(names)
    best = None
    variants = [("as derived", flat)]
    if small_enough(flat, NORMAL_FORM_LIMIT) and not any(e.has(qi) for e in flat for qi in q):
        variants.append(("trig normal form", [trig_normal_form(e, sin, cos, collect) for e in flat]))
    for label, exprs in variants:
        replacements, reduced = shared_subexpressions(exprs, taken)
        code = [sub for _, sub in replacements] + reduced
        ops = count_ops(code)
        if best is None or sum(ops.values()) < sum(best[3].values()):
            best = (label, replacements, reduced, ops)
    label, replacements, reduced, ops = best
    for sym, _ in replacements:
        names[sym] = str(sym)
    printer = KernelPrinter(names)
    lines = [f"const double {sym} = {printer.doprint(sub)};" for sym, sub in replacements]
    k = 0
    for arr, m in outputs:
        for j in range(len(m)):
            lines.append(f"{arr}[{j}] = {printer.doprint(reduced[k])};")
            k += 1
    used: set[sp.Basic] = set()
    for e in [sub for _, sub in replacements] + reduced:
        used |= e.free_symbols
    trig_used = [("s", i) for i in range(len(q)) if sin[i] in used]
    trig_used += [("c", i) for i in range(len(q)) if cos[i] in used]
    unused = [t for t in ("s", "c") if not any(kind == t for kind, _ in trig_used)]
    unused += [arr for arr, syms in inputs if not (set(syms) & used)]
    return Kernel(name, [a for a, _ in inputs], [a for a, _ in outputs], lines, unused, trig_used, ops, label)


def sympy_kernels(sys: DerivedSystem) -> dict[str, Kernel]:
    syms = {"q": sys.q, "qd": sys.qd, "v": sys.v, "a": sys.a, "pi": sys.pi}
    h = sys.C * sp.Matrix(sys.qd) + sys.G
    mats = {
        "H": sys.H,
        "C": sys.C,
        "G": sys.G,
        "Y": sys.Y,
        "h": h,
        "p": sys.tool_position,
        "R": sys.tool_rotation,
        "J": sys.tool_frame_jacobian,
        "jdot_qd": sys.tool_frame_jdot_qd,
        "Jp": sys.tool_jacobian,
        "jpdot_qd": sys.tool_jdot_qd,
    }
    out = {}
    for kname, (ins, outs) in KERNELS.items():
        out[kname] = sympy_kernel(kname, sys.q, [(a, syms[a]) for a in ins], [(o, mats[o]) for o in outs])
    return out


# --- CasADi -> C -----------------------------------------------------------------------------
# A CasADi SX Function is a list of scalar instructions over work variables; each becomes one C
# statement. (casadi.CodeGenerator writes the same arithmetic, but wrapped in a calling convention
# that fails -Wextra, exports a dozen helper symbols per function, and has copy loops that compilers
# turn into memset/memcpy calls, i.e. a dependency beyond libm.)
def _casadi_formats() -> dict[int, str]:
    unary = {
        "EXP": "exp", "LOG": "log", "SQRT": "sqrt", "SIN": "sin", "COS": "cos", "TAN": "tan",
        "ASIN": "asin", "ACOS": "acos", "ATAN": "atan", "FLOOR": "floor", "CEIL": "ceil",
        "FABS": "fabs", "ERF": "erf", "SINH": "sinh", "COSH": "cosh", "TANH": "tanh",
        "ASINH": "asinh", "ACOSH": "acosh", "ATANH": "atanh", "LOG1P": "log1p", "EXPM1": "expm1",
    }  # fmt: skip
    binary = {
        "POW": "pow", "CONSTPOW": "pow", "ATAN2": "atan2", "FMIN": "fmin", "FMAX": "fmax",
        "FMOD": "fmod", "COPYSIGN": "copysign", "HYPOT": "hypot", "REMAINDER": "remainder",
    }  # fmt: skip
    infix = {
        "ADD": "+", "SUB": "-", "MUL": "*", "DIV": "/", "LT": "<", "LE": "<=", "EQ": "==",
        "NE": "!=", "AND": "&&", "OR": "||",
    }  # fmt: skip
    formats = {getattr(ca, f"OP_{k}"): f"{v}({{0}})" for k, v in unary.items()}
    formats |= {getattr(ca, f"OP_{k}"): f"{v}({{0}}, {{1}})" for k, v in binary.items()}
    formats |= {getattr(ca, f"OP_{k}"): f"{{0}} {v} {{1}}" for k, v in infix.items()}
    formats |= {
        ca.OP_ASSIGN: "{0}",
        ca.OP_NEG: "-{0}",
        ca.OP_SQ: "{0}*{0}",
        ca.OP_TWICE: "2.0*{0}",
        ca.OP_INV: "1.0/{0}",
        ca.OP_NOT: "!{0}",
        ca.OP_SIGN: "({0} > 0.0) - ({0} < 0.0)",
        ca.OP_IF_ELSE_ZERO: "{0} ? {1} : 0.0",
    }
    return formats


_OP_KIND = {"+": "add", "-": "add", "*": "mul", "/": "div"}


def casadi_kernel(name: str, inputs: list[tuple[str, Any]], outputs: list[tuple[str, Any]]) -> Kernel:
    """Straight-line C from SX expressions of the SX symbols in ``inputs``; ``outputs`` are
    flattened row-major. CasADi's CSE first, so each sin/cos of a joint angle is computed once."""
    formats = _casadi_formats()
    flat = [ca.densify(ca.reshape(m.T, m.numel(), 1)) for _, m in outputs]
    flat = ca.cse(flat)
    f = ca.Function(f"kernel_{name}", [x for _, x in inputs], flat)
    if not f.is_a("SXFunction"):
        raise ValueError(f"kernel {name}: the system's CasADi functions must be SX (expandable)")
    ins, outs = [a for a, _ in inputs], [a for a, _ in outputs]
    lines: list[str] = []
    ops: dict[str, int] = {}
    used = set()
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        i, o = f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            used.add(ins[i[0]])
            lines.append(f"w{o[0]} = {ins[i[0]]}[{i[1]}];")
        elif op == ca.OP_OUTPUT:
            lines.append(f"{outs[o[0]]}[{o[1]}] = w{i[0]};")
        elif op == ca.OP_CONST:
            value = float(f.instruction_constant(k))
            if value != value or value in (float("inf"), float("-inf")):
                raise ValueError(f"kernel {name}: non-finite constant {value}")
            lines.append(f"w{o[0]} = {c_double(value)};")
        else:
            fmt = formats.get(op)
            if fmt is None:
                raise NotImplementedError(f"kernel {name}: CasADi operation {op} has no C form here")
            lines.append(f"w{o[0]} = {fmt.format(*[f'w{j}' for j in i])};")
            key = _casadi_op_kind(op, fmt)
            if key:
                ops[key] = ops.get(key, 0) + 1
    # declare the work variables the instructions use (CasADi may size its work vector larger)
    work = sorted({int(m) for line in lines for m in re.findall(r"\bw(\d+)\b", line)})
    if work:
        decl = wrap_declaration("double", [f"w{j}" for j in work], 96).replace("double(", "double ")
        lines.insert(0, decl[:-1] + ";")
    unused = ["s", "c"] + [a for a in ins if a not in used]
    return Kernel(name, ins, outs, lines, unused, [], ops, "casadi")


def _casadi_op_kind(op: int, fmt: str) -> str | None:
    if op in (ca.OP_ASSIGN,):
        return None
    if op in (ca.OP_SQ, ca.OP_TWICE):
        return "mul"
    if op == ca.OP_INV:
        return "div"
    if op == ca.OP_NEG:
        return "neg"
    for sym, kind in _OP_KIND.items():
        if fmt == f"{{0}} {sym} {{1}}":
            return kind
    if "(" in fmt and fmt[0].isalpha():
        return fmt.split("(")[0]
    return "other"


def casadi_kernels(sys: DerivedSystem) -> dict[str, Kernel]:
    """The kernels of a system whose model exists as CasADi Functions (``sys.functions``, else
    the CasADi emitter's translation)."""
    funcs = system_functions(sys)
    n, p = sys.n, len(sys.pi)
    length = {"q": n, "qd": n, "v": n, "a": n, "pi": p}
    fn_of = {"mass_matrix": "H", "coriolis_matrix": "C", "gravity": "G", "regressor": "Y"}
    kernels = {}
    table = dict(KERNELS)
    if "constraint_residual" in funcs:  # the chain closes numerically: the C checks it
        table["closure"] = (["q"], ["residual"])
        fn_of["closure"] = "constraint_residual"
    for kname, (ins, outs) in table.items():
        x = {a: ca.SX.sym(a, length[a]) for a in ins}
        if kname == "dynamics":
            H = funcs["H"](x["q"], x["pi"])
            h = funcs["C"](x["q"], x["qd"], x["pi"]) @ x["qd"] + funcs["G"](x["q"], x["pi"])
            values = [H, h]
        else:
            values = list(funcs[fn_of.get(kname, kname)].call([x[a] for a in ins]))
        kernels[kname] = casadi_kernel(kname, [(a, x[a]) for a in ins], list(zip(outs, values)))
    return kernels


# --- recursive forms -> C ----------------------------------------------------------------------
# kernel name -> (inputs, the forms' outputs); the public function passes s[], c[] (sin and cos of
# every revolute joint, computed once) and its own arrays.
TAPE_KERNELS: dict[str, tuple[list[str], list[str]]] = {
    "mass_matrix": (["q", "pi"], ["H"]),
    "coriolis_matrix": (["q", "qd", "pi"], ["C"]),
    "gravity": (["q", "pi"], ["G"]),
    "regressor": (["q", "qd", "v", "a"], ["Y"]),
    "dynamics": (["q", "qd", "pi"], ["H", "h"]),
    "inverse_dynamics": (["q", "qd", "qdd", "pi"], ["tau"]),
    "tool_position": (["q"], ["p"]),
    "tool_pose": (["q"], ["p", "R"]),
    "tool_jacobian": (["q"], ["J"]),
    "tool_jdot_qd": (["q", "qd"], ["Jdot_qd"]),
    "tool_point_jacobian": (["q"], ["Jp"]),
    "tool_point_jdot_qd": (["q", "qd"], ["Jpdot_qd"]),
}


def tape_kernels(sys: DerivedSystem) -> dict[str, Kernel]:
    """The kernels of an arm from its recursive forms: each the shared recursion its outputs need,
    one temporary per step, in the cheapest of its compact forms (``derive/tape_compact.py``)."""
    forms = sys.forms
    assert forms is not None
    out = {}
    for kname, (ins, outs) in TAPE_KERNELS.items():
        program = compact(forms.program(*outs))
        ck = c_kernel(program, f"kernel_{kname}", ins, outs, trig="arrays")
        used = program.used
        trig = [("s", i) for i, (s_, _) in sorted(program.angles.items()) if s_ in used]
        trig += [("c", i) for i, (_, c_) in sorted(program.angles.items()) if c_ in used]
        signature = wrap_declaration(f"static void {ck.name}", ck.params)
        out[kname] = Kernel(kname, ins, outs, ck.body, [], trig, ck.ops, "recursive", signature)
    return out


def function_kernels(sys: DerivedSystem, kernel_of: dict[str, str]) -> dict[str, Kernel]:
    """Kernels of the contract functions a system has only as CasADi Functions (``sys.functions``,
    e.g. the paper's appendix regressor as printed), printed from CasADi's instruction list;
    ``kernel_of`` maps a function's name to its kernel's."""
    out = {}
    for name, kname in kernel_of.items():
        if kname in KERNELS or name not in sys.functions:
            continue
        spec, f = FUNCTIONS[name], sys.functions[name]
        x = [ca.SX.sym(a, f.size1_in(i), f.size2_in(i)) for i, a in enumerate(spec.inputs)]
        out[kname] = casadi_kernel(kname, list(zip(spec.inputs, x)), [(spec.outputs[0], f(*x))])
    return out
