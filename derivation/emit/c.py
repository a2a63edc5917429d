"""DerivedSystem -> standalone C99: one header and one source per system, rendered from the jinja2
templates in ``templates/``, plus an example ``main.c`` and a ``Makefile`` for all systems.

Each system is emitted from the form it has. A system with sympy matrices goes through sympy's CSE
(in the trigonometric normal form when that is cheaper) and a C99 printer; sin and cos of every
joint angle are inputs of the expression kernels, so each call computes them once. A system whose
dynamics exist only as CasADi SX Functions (a cooperative chain whose follower arm closes by
Newton steps) is emitted from CasADi's own instruction list after CasADi's CSE, one C statement per
instruction, behind the same templates and the same public API.

Every system gets straight-line "kernels" (static functions of the arrays they read) and public
functions that check their inputs, compute sin/cos once, call the kernels and write the outputs.

The files carry a banner naming the description and its sha256, never a time: regenerating from
the same description gives the same bytes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE

from ..system import DerivedSystem

TEMPLATES = Path(__file__).resolve().parent / "templates"
FOLDER = "c"  # generated/c/<system>/ holds a system's C; generated/c/ the example and Makefile

# The matrices a system needs for the sympy form.
SYMPY_FIELDS = ("H", "C", "G", "Y", "tool_position", "tool_jacobian", "tool_jdot_qd")


def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def c_prefix(name: str) -> str:
    """``paper-arm`` -> ``paper_arm``: the prefix of every C name of a system."""
    prefix = name.replace("-", "_").lower()
    if not re.fullmatch(r"[a-z_][a-z0-9_]*", prefix):
        raise ValueError(f"system name {name!r}: gives C prefix {prefix!r}, which is not a C identifier")
    return prefix


def form_of(sys: DerivedSystem) -> str:
    """``"sympy"`` when every matrix is symbolic, else ``"casadi"``."""
    ok = all(isinstance(getattr(sys, f, None), sp.MatrixBase) for f in SYMPY_FIELDS)
    return "sympy" if ok else "casadi"


# --- what each argument is -------------------------------------------------------------------
@dataclass(frozen=True)
class Arg:
    name: str
    size: str  # "n", "p", "nn", "np", "3", "3n"
    unit: str
    doc: str


ARGS = {
    a.name: a
    for a in [
        Arg("q", "n", "rad", "joint angles"),
        Arg("qd", "n", "rad/s", "joint rates q'"),
        Arg("v", "n", "rad/s", "the velocity slot of Y(q, q', v, a) pi = H a + C(q, q') v + G"),
        Arg("a", "n", "rad/s^2", "the acceleration slot of Y"),
        Arg("qdd", "n", "rad/s^2", "joint accelerations q''"),
        Arg("tau", "n", "N m", "joint torques"),
        Arg("pi", "p", "SI (kg, kg m, kg m^2)", "model parameters, in PARAM_NAMES order"),
        Arg("H", "nn", "kg m^2", "joint-space inertia matrix, row-major"),
        Arg("C", "nn", "kg m^2/s", "Coriolis/centrifugal matrix (Christoffel form), row-major"),
        Arg("G", "n", "N m", "gravity torques"),
        Arg("Y", "np", "N m per unit of pi_k", "regressor, row-major: Y[i*N_PARAMS + k]"),
        Arg("p", "3", "m", "tool point in the base frame"),
        Arg("J", "3n", "m/rad", "tool point Jacobian dp/dq, row-major"),
        Arg("jdot_qd", "3", "m/s^2", "J'(q, q') q'"),
        Arg("q_des", "n", "rad", "desired joint angles"),
        Arg("qd_des", "n", "rad/s", "desired joint rates"),
        Arg("qdd_des", "n", "rad/s^2", "desired joint accelerations"),
        Arg("pi_hat", "p", "units of pi", "current parameter estimate"),
        Arg("lambda", "n", "1/s", "diagonal of Lambda"),
        Arg("kd", "n", "N m s/rad", "diagonal of K_D"),
        Arg("kpi", "p", "(units of Y^T sigma) s / (units of pi)", "diagonal of K_pi, no zero entry"),
        Arg("pi_lo", "p", "units of pi", "lower corner of the projection box, or NULL"),
        Arg("pi_hi", "p", "units of pi", "upper corner of the projection box, or NULL"),
        Arg("pi_hat_dot", "p", "units of pi per second", "pi_hat' = K_pi^-1 Y^T sigma, projected"),
        Arg("pi0", "p", "units of pi", "nominal parameters"),
        Arg("rho", "p", "units of pi", "bounds |pi - pi0| <= rho, each >= 0"),
        Arg("eps", "p", "units of Y^T sigma", "boundary-layer widths, each > 0 (norm_bound uses eps[0])"),
        Arg("norm_bound", "flag", "", "0: per-parameter law (Eq. 30); nonzero: norm bound (Eq. 27)"),
        Arg("u", "p", "units of pi", "robust correction, pi0 + u is the parameter vector used; may be NULL"),
    ]
}


@dataclass
class Api:
    """One public C function; ``backend`` is the name every coopgen backend answers to."""

    name: str
    backend: str
    inputs: list[str]
    outputs: list[str]
    summary: str
    kernels: list[str]
    extra_ops: str = ""


API = [
    Api("mass_matrix", "H", ["q", "pi"], ["H"], "H(q) for parameters pi.", ["mass_matrix"]),
    Api(
        "coriolis_matrix",
        "C",
        ["q", "qd", "pi"],
        ["C"],
        "C(q, q') in Christoffel form: H' - 2C is skew, C q' the velocity torques.",
        ["coriolis_matrix"],
    ),
    Api("gravity", "G", ["q", "pi"], ["G"], "G(q), the gravity torques.", ["gravity"]),
    Api(
        "regressor",
        "Y",
        ["q", "qd", "v", "a"],
        ["Y"],
        "Slotine-Li regressor: Y(q, q', v, a) pi = H(q) a + C(q, q') v + G(q).",
        ["regressor"],
    ),
    Api(
        "inverse_dynamics",
        "inverse_dynamics",
        ["q", "qd", "qdd", "pi"],
        ["tau"],
        "tau = H(q) q'' + C(q, q') q' + G(q).",
        ["dynamics"],
        "plus N^2 multiply-adds",
    ),
    Api(
        "forward_dynamics",
        "forward_dynamics",
        ["q", "qd", "tau", "pi"],
        ["qdd"],
        "q'' = H(q)^-1 (tau - C(q, q') q' - G(q)), by LU with partial pivoting.",
        ["dynamics"],
        "plus an N x N LU solve",
    ),
    Api("tool_position", "tool_position", ["q"], ["p"], "Tool point position.", ["tool_position"]),
    Api("tool_jacobian", "tool_jacobian", ["q"], ["J"], "Tool point Jacobian.", ["tool_jacobian"]),
    Api(
        "tool_jdot_qd",
        "tool_jdot_qd",
        ["q", "qd"],
        ["jdot_qd"],
        "The velocity-product part of the tool point's acceleration.",
        ["tool_jdot_qd"],
    ),
    Api(
        "adaptive_step",
        "adaptive_step",
        ["q", "qd", "q_des", "qd_des", "qdd_des", "pi_hat", "lambda", "kd", "kpi", "pi_lo", "pi_hi"],
        ["tau", "pi_hat_dot"],
        "Adaptive law (Eqs. 11-21): tau = Y(q, q', v0, a0) pi_hat + K_D sigma, pi_hat' = K_pi^-1 Y^T sigma.",
        ["regressor"],
        "plus 2 N P multiply-adds",
    ),
    Api(
        "robust_step",
        "robust_step",
        ["q", "qd", "q_des", "qd_des", "qdd_des", "pi0", "rho", "eps", "lambda", "kd", "norm_bound"],
        ["tau", "u"],
        "Robust law (Eqs. 23-30): w = Y^T sigma, u from w, tau = Y(q, q', v0, a0) (pi0 + u) + K_D sigma.",
        ["regressor"],
        "plus 2 N P multiply-adds",
    ),
]

NULLABLE = ("pi_lo", "pi_hi", "u")

# kernel name -> (inputs, outputs); each kernel is one static function of the source
KERNELS: dict[str, tuple[list[str], list[str]]] = {
    "mass_matrix": (["q", "pi"], ["H"]),
    "coriolis_matrix": (["q", "qd", "pi"], ["C"]),
    "gravity": (["q", "pi"], ["G"]),
    "regressor": (["q", "qd", "v", "a"], ["Y"]),
    "dynamics": (["q", "qd", "pi"], ["H", "h"]),  # h = C(q, q') q' + G(q)
    "tool_position": (["q"], ["p"]),
    "tool_jacobian": (["q"], ["J"]),
    "tool_jdot_qd": (["q", "qd"], ["jdot_qd"]),
}


# --- sympy -> C ------------------------------------------------------------------------------
class KernelPrinter(C99CodePrinter):
    """C99 with a fixed symbol -> C name map; small integer powers as products (pow() costs a
    library call where two multiplications do)."""

    def __init__(self, names: dict[sp.Symbol, str]):
        super().__init__()
        self.names = names

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        try:
            return self.names[expr]
        except KeyError:
            raise ValueError(f"symbol {expr} has no C name in this kernel") from None

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exp = expr.args
        if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
            b = self.parenthesize(base, PRECEDENCE["Mul"])
            product = "*".join([b] * abs(int(exp)))
            return product if exp > 0 else f"1.0/({product})"
        return super()._print_Pow(expr)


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
    variant: str = "as derived"  # or "trig normal form", "casadi"

    @property
    def summary(self) -> str:
        return ops_summary(self.ops)

    @property
    def signature(self) -> str:
        params = ["const double *s", "const double *c"] + [f"const double *{a}" for a in self.inputs]
        return wrap_declaration(
            f"static void kernel_{self.name}", params + [f"double *{a}" for a in self.outputs]
        )


def count_ops(exprs: list[sp.Expr]) -> dict[str, int]:
    """Operations of straight-line code as the printer writes it: ``add`` (and subtract),
    ``mul``, ``div``, ``neg`` and one entry per library function (``sqrt``, ``pow``, ...).
    Rational constants are folded by the compiler and cost nothing."""
    tally: dict[str, int] = {}

    def bump(key: str, k: int = 1) -> None:
        if k > 0:
            tally[key] = tally.get(key, 0) + k

    def walk(e: sp.Basic, in_add: bool = False) -> None:
        # a negative term of a sum is printed as a subtraction, elsewhere as a unary minus
        if e.is_Atom:
            return
        if e.is_Add:
            bump("add", len(e.args) - 1)
        elif e.is_Mul:
            coeff, factors = e.as_coeff_mul()
            num = [f for f in factors if not (f.is_Pow and f.exp.is_negative)]
            den = [f for f in factors if f.is_Pow and f.exp.is_negative]
            if coeff.is_negative and not in_add:
                bump("neg")
            bump("mul", len(num) + (abs(coeff) != 1) - 1)
            if den:
                bump("div")
                bump("mul", len(den) - 1)
                for f in den:
                    walk(sp.Pow(f.base, -f.exp))
                for f in num:
                    walk(f)
                return
        elif e.is_Pow:
            exp = e.exp
            if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
                bump("mul", abs(int(exp)) - 1)
                bump("div", 1 if exp < 0 else 0)
            elif exp == -1:
                bump("div")
            else:
                bump("sqrt" if exp == sp.Rational(1, 2) else "pow")
        elif isinstance(e, sp.Function):
            bump(type(e).__name__.lower())
        for arg in e.args:
            walk(arg, e.is_Add)

    for e in exprs:
        walk(e)
    return tally


def ops_summary(ops: dict[str, int]) -> str:
    keys = sorted(ops, key=lambda k: (-ops[k], k))
    return ", ".join(f"{ops[k]} {k}" for k in keys) if keys else "no arithmetic"


def trig_normal_form(
    e: sp.Expr, sin: list[sp.Symbol], cos: list[sp.Symbol], collect: list[sp.Symbol]
) -> sp.Expr:
    """The polynomial ``e`` in s_i = sin(q_i), c_i = cos(q_i) reduced modulo s_i^2 + c_i^2 = 1 (every
    s_i to degree <= 1), then collected in ``collect``. A normal form, not a search: linear in the
    number of expanded terms."""
    e = sp.expand(e)
    if e == 0 or not (e.free_symbols & set(sin)):
        return sp.collect(e, collect) if e != 0 else e
    gens = sorted(e.free_symbols, key=str)
    terms = []
    for monomial, coeff in sp.Poly(e, *gens).terms():
        t = coeff
        for g, k in zip(gens, monomial):
            if k >= 2 and g in sin:
                t *= g ** (k % 2) * (1 - cos[sin.index(g)] ** 2) ** (k // 2)
            else:
                t *= g**k
        terms.append(t)
    return sp.collect(sp.expand(sp.Add(*terms)), collect)


# Expanding into the normal form costs time that grows with the expanded size: a kernel whose
# derived expressions have more tree nodes than this keeps them as derived (a general 3-DoF arm
# with 30 standard parameters would take minutes and gain nothing).
NORMAL_FORM_LIMIT = 6000


def _small(exprs: list[sp.Expr], limit: int) -> bool:
    """Whether the expression trees have at most ``limit`` nodes in all (stops counting there)."""
    count = 0
    for e in exprs:
        for _ in sp.preorder_traversal(e):
            count += 1
            if count > limit:
                return False
    return True


def _cse(flat: list[sp.Expr], taken: set[sp.Symbol]) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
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
    if _small(flat, NORMAL_FORM_LIMIT) and not any(e.has(qi) for e in flat for qi in q):
        variants.append(("trig normal form", [trig_normal_form(e, sin, cos, collect) for e in flat]))
    for label, exprs in variants:
        replacements, reduced = _cse(exprs, taken)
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
        "J": sys.tool_jacobian,
        "jdot_qd": sys.tool_jdot_qd,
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
    import casadi as ca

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
    import casadi as ca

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
            lines.append(f"w{o[0]} = {_c_double(value)};")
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
    import casadi as ca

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
    import casadi as ca

    from . import casadi as emit_casadi

    funcs = emit_casadi.system_functions(sys)
    n, p = sys.n, len(sys.pi)
    length = {"q": n, "qd": n, "v": n, "a": n, "pi": p}
    fn_of = {"mass_matrix": "H", "coriolis_matrix": "C", "gravity": "G", "regressor": "Y"}
    kernels = {}
    for kname, (ins, outs) in KERNELS.items():
        x = {a: ca.SX.sym(a, length[a]) for a in ins}
        if kname == "dynamics":
            H = funcs["H"](x["q"], x["pi"])
            h = funcs["C"](x["q"], x["qd"], x["pi"]) @ x["qd"] + funcs["G"](x["q"], x["pi"])
            values = [H, h]
        else:
            values = [funcs[fn_of.get(kname, kname)](*[x[a] for a in ins])]
        kernels[kname] = casadi_kernel(kname, [(a, x[a]) for a in ins], list(zip(outs, values)))
    return kernels


# --- rendering -------------------------------------------------------------------------------
def _size(arg: Arg, N: str, P: str) -> str:
    return {
        "n": N,
        "p": P,
        "nn": f"{N} * {N}",
        "np": f"{N} * {P}",
        "3": "3",
        "3n": f"3 * {N}",
        "flag": "",
    }[arg.size]


def system_context(sys: DerivedSystem, form: str | None = None) -> dict[str, Any]:
    prefix = c_prefix(sys.name)
    P_ = prefix.upper()
    form = form or form_of(sys)
    if form == "sympy":
        kernels = sympy_kernels(sys)
    elif form == "casadi":
        kernels = casadi_kernels(sys)
    else:
        raise ValueError(f"form {form!r}: expected 'sympy' or 'casadi'")
    N, P = f"{P_}_N_JOINTS", f"{P_}_N_PARAMS"
    apis = []
    for api in API:
        trig = sorted({t for k in api.kernels for t in kernels[k].trig}, key=lambda t: (t[1], t[0]))
        args = []
        for position, name in enumerate(api.inputs + api.outputs, start=1):
            a = ARGS[name]
            args.append(
                {
                    "name": name,
                    "position": position,
                    "size": _size(a, N, P),
                    "unit": a.unit,
                    "doc": a.doc,
                    "output": name in api.outputs,
                    "flag": a.size == "flag",
                    "nullable": name in NULLABLE,
                }
            )
        ops = f"{len(trig)} sin/cos calls (once per call); " if form == "sympy" else ""
        ops += "; ".join(f"{k}: {ops_summary(kernels[k].ops)}" for k in api.kernels)
        apis.append(
            {
                "name": api.name,
                "backend": api.backend,
                "signature": c_signature(prefix, api),
                "summary": api.summary,
                "args": args,
                "kernels": api.kernels,
                "trig": trig,
                "ops": ops + (f"; {api.extra_ops}" if api.extra_ops else ""),
                "simple": api.name
                not in ("inverse_dynamics", "forward_dynamics", "adaptive_step", "robust_step"),
            }
        )
    param_sets = [{"name": k, "numbers": [_c_double(x) for x in v]} for k, v in sys.param_sets.items()]
    return {
        "system": sys.name,
        "kind": sys.kind,
        "prefix": prefix,
        "PREFIX": P_,
        "source": sys.source,
        "sha256": sys.source_sha256,
        "form": form,
        "n": sys.n,
        "n_params": len(sys.pi),
        "param_names": list(sys.param_names),
        "param_sets": param_sets,
        "kernels": [kernels[k] for k in KERNELS],
        "api": apis,
        "gravity": _c_double(sys.gravity),
    }


def wrap_declaration(head: str, params: list[str], width: int = 100) -> str:
    """``head(p1, p2, ...)``, wrapped after a comma and aligned when longer than ``width``."""
    lines, line = [], head + "("
    for i, par in enumerate(params):
        piece = par + (", " if i < len(params) - 1 else ")")
        if len(line) + len(piece.rstrip()) > width and i > 0:
            lines.append(line.rstrip())
            line = " " * (len(head) + 1)
        line += piece
    lines.append(line)
    return "\n".join(lines)


def c_signature(prefix: str, api: Api) -> str:
    params = []
    for name in api.inputs + api.outputs:
        if ARGS[name].size == "flag":
            params.append(f"int {name}")
        elif name in api.outputs:
            params.append(f"double *{name}")
        else:
            params.append(f"const double *{name}")
    return wrap_declaration(f"int {prefix}_{api.name}", params)


def _c_double(x: float) -> str:
    r = repr(float(x))
    return r if any(ch in r for ch in ".eEn") else r + ".0"


def render_system(sys: DerivedSystem, folder: Path, form: str | None = None) -> dict[str, Any]:
    """Write ``<prefix>.h`` and ``<prefix>.c`` into ``folder``; return what model.json records."""
    ctx = system_context(sys, form)
    env = environment()
    folder.mkdir(parents=True, exist_ok=True)
    prefix = ctx["prefix"]
    (folder / f"{prefix}.h").write_text(env.get_template("system.h.jinja").render(ctx))
    (folder / f"{prefix}.c").write_text(env.get_template("system.c.jinja").render(ctx))
    return {
        "prefix": prefix,
        "form": ctx["form"],
        "header": f"{FOLDER}/{sys.name}/{prefix}.h",
        "source": f"{FOLDER}/{sys.name}/{prefix}.c",
        "operations": {k.name: k.ops for k in ctx["kernels"]},
    }


def emit(sys: DerivedSystem, folder: Path) -> dict[str, Any]:
    """The generate step's emitter: ``folder`` is ``<out>/<system>``; the C goes to
    ``<out>/c/<system>/``."""
    return render_system(sys, folder.parent / FOLDER / sys.name)


def example_state(sys: DerivedSystem) -> list[float]:
    """A state for the example: near the nominal pose of a cooperative system (where its follower
    arms reach), else a generic one."""
    arms = sys.extra.get("cooperative", {}).get("arms", [])
    base = arms[0].get("q_nominal") if arms else None
    if base is None:
        return [round(0.3 - 0.2 * i, 6) for i in range(sys.n)]
    return [round(float(x) + 0.05 * (-1) ** i, 6) for i, x in enumerate(base)]


def finish(systems: dict[str, DerivedSystem], out: Path) -> None:
    """After all systems: ``<out>/c/main.c``, ``Makefile`` and ``README.md`` over every system."""
    entries = []
    for name in sorted(systems):
        sys = systems[name]
        prefix = c_prefix(name)
        entries.append(
            {
                "q": [_c_double(x) for x in example_state(sys)],
                "system": name,
                "prefix": prefix,
                "PREFIX": prefix.upper(),
                "source": sys.source,
                "sha256": sys.source_sha256,
                "n": sys.n,
                "n_params": len(sys.pi),
            }
        )
    env = environment()
    folder = out / FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    ctx = {"systems": entries}
    for template, target in (
        ("main.c.jinja", "main.c"),
        ("Makefile.jinja", "Makefile"),
        ("README.md.jinja", "README.md"),
    ):
        (folder / target).write_text(env.get_template(template).render(ctx))
