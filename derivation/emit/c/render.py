"""DerivedSystem -> standalone C99: ``<system>/c/`` holds one header (the documented API), one
source, an example and a Makefile, rendered from the jinja2 templates in ``templates/``.

The public functions are those of ``coopgen.contract`` that the C carries, every controller's
step (``coopgen.control.CONTROLLERS``, each with its template block in ``templates/controllers/``)
and every controller's whole-run simulator (``templates/simulate.c.jinja`` with the controller's
hook); their signatures, argument documentation and checks are rendered from those declarations,
never written here. Each public function checks its inputs, computes sin/cos once, calls the kernels
(``kernels.py``) and writes its outputs only when they are finite. The files carry a banner naming
the description and its sha256, never a time: regenerating from the same description gives the
same bytes.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import jinja2

from coopgen.contract import ARGS, FUNCTIONS, KINEMATICS, Arg, FunctionSpec
from coopgen.control import CONTROLLERS

from ...derive.system import DerivedSystem
from .kernels import Kernel, casadi_kernels, form_of, function_kernels, sympy_kernels, tape_kernels
from .printer import CCode, c_double, c_text, ops_summary, wrap_declaration

TEMPLATES = Path(__file__).resolve().parent / "templates"
FOLDER = "c"  # <system>/c/ holds a system's C

# The kernels each public function calls (the C implementation plan, not a signature).
KERNELS_OF = {
    "H": ["mass_matrix"],
    "C": ["coriolis_matrix"],
    "G": ["gravity"],
    "Y": ["regressor"],
    "inverse_dynamics": ["dynamics"],
    "forward_dynamics": ["dynamics"],
    **{name: [name] for name in KINEMATICS},
    "printed_Y": ["printed_regressor"],  # the paper's appendix regressor, printed from its CasADi form
    "constraint_map": ["constraint_map"],  # a cooperative system's W(q), printed from its CasADi form
}
# Functions whose whole body is one kernel call on their own arguments.
ONE_KERNEL = ("H", "C", "G", "Y", *KINEMATICS, "printed_Y", "constraint_map")
CLOSED_CHAIN = ("H", "C", "G", "Y", "inverse_dynamics", "forward_dynamics")
# The kernels a simulator's RK4 stage calls (for the sin/cos it needs and its operation count).
SIMULATION_KERNELS = ["regressor", "dynamics", "mass_matrix"]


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


def c_type(prefix: str, arg: Arg, output: bool) -> str:
    """The C type of an argument: arrays by pointer, flags, counts and scalars by value (an int
    output by pointer), a function by its pointer typedef."""
    if arg.flag or arg.integer:
        return "int *" if output else "int "
    if arg.function is not None:
        return f"{prefix}_{FUNCTIONS[arg.function].c_name}_fn "
    if arg.scalar:
        return "double "
    return "double *" if output else "const double *"


def c_signature(prefix: str, spec: FunctionSpec, table: dict[str, Arg]) -> str:
    params = [c_type(prefix, arg, arg.name in spec.outputs) + arg.name for arg in spec.args(table)]
    return wrap_declaration(f"int {prefix}_{spec.c_name}", params)


def function_typedef(prefix: str, name: str) -> dict[str, str]:
    """``typedef int (*<prefix>_<c_name>_fn)(...)``: a pointer to a function of the contract."""
    spec = FUNCTIONS[name]
    head = f"typedef int (*{prefix}_{spec.c_name}_fn)"
    declaration = c_signature(prefix, spec, ARGS).replace(f"int {prefix}_{spec.c_name}", head, 1)
    doc = f"a function with the signature of {prefix}_{spec.c_name}"
    return {"doc": CCode(doc), "declaration": CCode(declaration)}


def _ctype_label(arg: Arg, output: bool) -> str:
    if arg.array:
        return CCode(f"[{arg.c_length()}]")
    if arg.flag or arg.integer:
        return CCode("int *" if output else "int")
    return CCode("function" if arg.function is not None else "double")


def argument_context(arg: Arg, position: int, output: bool) -> dict[str, Any]:
    """What the templates know of one argument of a public function (its position counts from 1,
    as the error codes -k do)."""
    return {
        "name": arg.name,
        "position": position,
        "length": CCode(arg.c_length()),
        "unit": CCode(arg.unit),
        "doc": CCode(arg.doc),
        "output": output,
        "flag": arg.flag,
        "nullable": arg.nullable,
        "array": arg.array,
        "integer": arg.integer,
        "ctype": _ctype_label(arg, output),
        "fill": CCode("-HUGE_VAL" if arg.name.endswith("_lo") else "HUGE_VAL"),  # a NULL box's corner
    }


def _function(
    prefix: str, spec: FunctionSpec, table: dict[str, Arg], kernels: dict[str, Kernel], plan: list[str],
    controller: str | None, form: str, closure: bool,
) -> dict[str, Any]:  # fmt: skip
    args = [argument_context(a, k, a.name in spec.outputs) for k, a in enumerate(spec.args(table), start=1)]
    trig = sorted({t for k in plan for t in kernels[k].trig}, key=lambda t: (t[1], t[0]))
    ops = f"{len(trig)} sin/cos calls (once per call); " if form != "casadi" else ""
    ops += "; ".join(f"{k}: {ops_summary(kernels[k].ops)}" for k in plan)
    return {
        "name": spec.name,
        "c_name": spec.c_name,
        "signature": CCode(c_signature(prefix, spec, table)),
        "summary": CCode(spec.summary),
        "args": args,
        "pos": {a["name"]: a["position"] for a in args},
        "kernels": plan,
        "trig": trig,
        "ops": CCode(ops),
        "one_kernel": spec.name in ONE_KERNEL or plan == [spec.name],
        "closure": closure and (spec.name in CLOSED_CHAIN or controller is not None),
        "controller": controller,
    }


def system_context(sys: DerivedSystem, form: str | None = None) -> dict[str, Any]:
    prefix = c_prefix(sys.name)
    form = form or form_of(sys)
    if form == "sympy":
        kernels = sympy_kernels(sys)
    elif form == "casadi":
        kernels = casadi_kernels(sys)
    elif form == "recursive":
        kernels = tape_kernels(sys)
    else:
        raise ValueError(f"form {form!r}: expected 'recursive', 'sympy' or 'casadi'")
    closure = "closure" in kernels
    extra = function_kernels(sys, {name: plan[0] for name, plan in KERNELS_OF.items()})
    kernels |= extra
    plans = dict(KERNELS_OF)
    if "inverse_dynamics" in kernels and form == "recursive":  # the recursive forms have Newton-Euler
        plans["inverse_dynamics"] = ["inverse_dynamics"]
    functions = [
        _function(prefix, FUNCTIONS[name], ARGS, kernels, plan, None, form, closure)
        for name, plan in plans.items()
        if all(k in kernels for k in plan)
    ]
    for ctrl in CONTROLLERS.values():
        table = ARGS | ctrl.step_args
        functions.append(
            _function(prefix, ctrl.step, table, kernels, ["regressor"], ctrl.name, form, closure)
        )
    simulations = [simulation(prefix, ctrl, kernels, form, closure) for ctrl in CONTROLLERS.values()]
    param_sets = [{"name": k, "numbers": [CCode(c_double(x)) for x in v]} for k, v in sys.param_sets.items()]
    return {
        "system": sys.name,
        "kind": sys.kind,
        "prefix": prefix,
        "PREFIX": prefix.upper(),
        "source": sys.source,
        "sha256": sys.source_sha256,
        "form": form,
        "n": sys.n,
        "m": arm_joints(sys),
        "n_params": len(sys.pi),
        "param_names": list(sys.param_names),
        "param_sets": param_sets,
        "kernels": list(kernels.values()),
        "functions": functions,
        "simulations": simulations,
        "sim": simulation_sizes(simulations, kernels),
        "typedefs": [function_typedef(prefix, name) for name in _pointed_functions()],
        "by_name": {f["name"]: f for f in functions},
        "closure": closure,
        "gravity": CCode(c_double(sys.gravity)),
        "joints": [_joint(j) for j in sys.joints],
        "example_q": [CCode(c_double(x)) for x in example_state(sys)],
    }


def _joint(j: dict[str, Any]) -> dict[str, Any]:
    """A joint's limits as C constants: HUGE_VAL where the description gives none."""

    def bound(value: float | None, sign: str) -> str:
        return CCode(f"{sign}HUGE_VAL" if value is None else c_double(value))

    return {
        "name": j["name"],
        "prismatic": int(j["type"] == "prismatic"),
        "lower": bound(j["lower"], "-"),
        "upper": bound(j["upper"], ""),
        "velocity": bound(j["velocity"], ""),
        "effort": bound(j["effort"], ""),
    }


def simulation(
    prefix: str, ctrl: Any, kernels: dict[str, Kernel], form: str, closure: bool
) -> dict[str, Any]:
    """A controller's simulator: the function's context, its state (the step input it starts
    from) and its logged signals, with their C lengths."""
    spec, table = ctrl.simulation, ctrl.simulation_args
    f = _function(prefix, spec, table, kernels, SIMULATION_KERNELS, ctrl.name, form, closure)
    state = ctrl.state
    f["state"] = {"input": state.name, "length": state.size.upper()} if state is not None else None
    f["signals"], offset = [], []
    for sig in ctrl.signals:
        f["signals"].append(
            {"name": f"log_{sig.name}", "length": sig.size.upper(), "offset": " + ".join(offset) or "0"}
        )
        offset.append(sig.size.upper())
    f["signals_length"] = " + ".join(offset) or "0"
    return f


def simulation_sizes(simulations: list[dict[str, Any]], kernels: dict[str, Kernel]) -> dict[str, Any]:
    """What the simulators share: the most signals one logs (at least 1), the sin/cos a stage needs."""
    trig = sorted({t for k in SIMULATION_KERNELS for t in kernels[k].trig}, key=lambda t: (t[1], t[0]))
    return {"signal_count": max([len(f["signals"]) for f in simulations] + [1]), "trig": trig}


def _pointed_functions() -> list[str]:
    """The contract functions that some simulator takes a pointer to."""
    names = {a.function for ctrl in CONTROLLERS.values() for a in ctrl.simulation_args.values() if a.function}
    return sorted(names)


def arm_joints(sys: DerivedSystem) -> int:
    """M: the joints of all arms of a cooperative system (N for one arm)."""
    arms = sys.extra.get("cooperative", {}).get("arms", [])
    return sum(int(a["n_joints"]) for a in arms) if arms else sys.n


def example_state(sys: DerivedSystem) -> list[float]:
    """A state for the example: near the nominal pose of a cooperative system (where its follower
    arms reach), else a generic one."""
    arms = sys.extra.get("cooperative", {}).get("arms", [])
    base = arms[0].get("q_nominal") if arms else None
    if base is None:
        return [round(0.3 - 0.2 * i, 6) for i in range(sys.n)]
    return [round(float(x) + 0.05 * (-1) ** i, 6) for i, x in enumerate(base)]


RENDERED = (
    ("system.h.jinja", "{prefix}.h"),
    ("system.c.jinja", "{prefix}.c"),
    ("example.c.jinja", "example.c"),
    ("Makefile.jinja", "Makefile"),
    ("README.md.jinja", "README.md"),
)


def escape_context(value: Any) -> Any:
    """Every string of a template context escaped for C (``c_text``), except the emitter's own
    code (``CCode``); kernels carry code only. Rendering goes through here, so no name, title or
    description text reaches the C unescaped, whatever the reader let through."""
    if isinstance(value, CCode) or isinstance(value, Kernel):
        return value
    if isinstance(value, str):
        return c_text(value)
    if isinstance(value, dict):
        return {k: escape_context(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(escape_context(v) for v in value)
    return value


def render_system(sys: DerivedSystem, folder: Path, form: str | None = None) -> dict[str, Any]:
    """Write the system's C into ``folder``; return what model.json records (paths relative to
    the system's folder)."""
    ctx = escape_context(system_context(sys, form))
    env = environment()
    folder.mkdir(parents=True, exist_ok=True)
    prefix = ctx["prefix"]
    for template, target in RENDERED:
        (folder / target.format(prefix=prefix)).write_text(env.get_template(template).render(ctx))
    return {
        "prefix": prefix,
        "form": ctx["form"],
        "header": f"{FOLDER}/{prefix}.h",
        "source": f"{FOLDER}/{prefix}.c",
        "operations": {k.name: k.ops for k in ctx["kernels"]},
    }


def emit(sys: DerivedSystem, folder: Path) -> dict[str, Any]:
    """The generate step's emitter: ``folder`` is ``<out>/<system>``; the C goes to its ``c/``."""
    return render_system(sys, folder / FOLDER)
