"""A cell's standalone C99: ``<system>/c/`` holds ``<prefix>.h``, ``<prefix>.c``, an example, a
Makefile and a README, rendered from ``templates/cell*.jinja``; the whole-run simulators' context
is ``cell_run.py``.

Every public function is one of the contract's cell functions (``coopgen.contract``, kind
"cell"), with the same arguments. The inverse kinematics is one kernel (the arms' joints from x);
each public function that needs the joints runs it once, checks that both grasps close there, and
hands the joints to its own kernel, so the long Newton program is printed once, not per function.
Kernels are printed from CasADi's instruction list (``kernels.casadi_kernel``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import casadi as ca

from coopgen.contract import ARGS, CELL_FUNCTIONS, FunctionSpec, c_dim
from coopgen.control import CONTROLLERS, Controller
from coopgen.objectspace.control import object_step, step_table

from ...derive.object_functions import CellSymbols, cell_outputs
from ...derive.object_ik import arm_joints
from ...derive.system import DerivedSystem
from .cell_controllers import controller_kernels, step_extras
from .cell_run import simulators
from .kernels import Kernel, casadi_kernel
from .printer import CCode, c_double, ops_summary, wrap_declaration
from .render import FOLDER, argument_context, c_prefix, c_signature, environment, escape_context

CLOSURE_TOL = 1e-9  # m and rad: a grasp this far from its tool frame is not held


def cell_kernel(name: str, inputs: list[tuple[str, ca.SX]], outputs: list[tuple[str, ca.SX]]) -> Kernel:
    k = casadi_kernel(name, inputs, outputs)
    params = [f"const double *{a}" for a, _ in inputs] + [f"double *{a}" for a, _ in outputs]
    k.signature_text = wrap_declaration(f"static void kernel_{name}", params)
    k.unused = [a for a in k.unused if a not in ("s", "c")]
    return k


def cell_kernels(sys: DerivedSystem) -> dict[str, Kernel]:
    """``ik`` (x -> q_arms) and one kernel per cell function of its inputs and q_arms."""
    cell = sys.cell
    s = CellSymbols.of(cell)
    q_arms = ca.SX.sym("q_arms", cell.m)
    qs, k = [], 0
    for arm in cell.arms:
        qs.append(q_arms[k : k + arm.blocks.n])
        k += arm.blocks.n
    outputs = cell_outputs(cell, s, qs)
    symbols = s.inputs()
    kernels = {
        "ik": cell_kernel(
            "ik", [("x", s.x)], [("q_arms", ca.vertcat(*arm_joints(cell.arms, s.x, cell.x_nominal)))]
        )
    }
    for spec in CELL_FUNCTIONS:
        if spec.name == "cell_arm_configurations":
            continue  # the ik kernel itself
        ins = [(a, symbols[a]) for a in spec.inputs] + [("q_arms", q_arms)]
        outs = [(o, outputs[spec.name][o]) for o in spec.outputs]
        kernels[spec.name] = cell_kernel(spec.name, ins, outs)
    kernels.update(controller_kernels(cell, q_arms, qs, cell_kernel))
    return kernels


def _controller(prefix: str, law: type[Controller], kernels: dict[str, Kernel]) -> dict[str, Any]:
    spec, table = object_step(law), step_table(law)
    args = [argument_context(a, k, a.name in spec.outputs) for k, a in enumerate(spec.args(table), start=1)]
    return {
        "name": spec.name,
        "signature": CCode(c_signature(prefix, spec, table)),
        "summary": CCode(spec.summary),
        "args": args,
        "kernel": spec.name,
        "extras": [{"name": name, "length": CCode(c_dim(size))} for name, size in step_extras(law)],
        "targets": [f"r_{o}" for o in spec.outputs] + [f"x_{name}" for name, _ in step_extras(law)],
        "ops": CCode(ops_summary(kernels[spec.name].ops)),
    }


def _function(prefix: str, spec: FunctionSpec, kernels: dict[str, Kernel]) -> dict[str, Any]:
    args = [argument_context(a, k, a.name in spec.outputs) for k, a in enumerate(spec.args(ARGS), start=1)]
    own = kernels.get(spec.name)
    joints = own is None or "q_arms" not in own.unused
    plan = ["ik"] + ([spec.name] if own is not None else [])
    return {
        "name": spec.name,
        "c_name": spec.c_name,
        "signature": CCode(c_signature(prefix, spec, ARGS)),
        "summary": CCode(spec.summary),
        "args": args,
        "kernel": own.name if own is not None else None,
        "joints": joints,
        "has_x": "x" in spec.inputs,
        "ops": CCode("; ".join(f"{k}: {ops_summary(kernels[k].ops)}" for k in plan if k in kernels)),
    }


def cell_context(sys: DerivedSystem) -> dict[str, Any]:
    cell = sys.cell
    prefix = c_prefix(sys.name)
    kernels = cell_kernels(sys)
    functions = [_function(prefix, spec, kernels) for spec in CELL_FUNCTIONS]
    controllers = [_controller(prefix, law, kernels) for law in CONTROLLERS.values()]
    param_sets = [{"name": k, "numbers": [CCode(c_double(x)) for x in v]} for k, v in sys.param_sets.items()]
    return {
        "system": sys.name,
        "prefix": prefix,
        "PREFIX": prefix.upper(),
        "source": sys.source,
        "sha256": sys.source_sha256,
        "n": cell.n,
        "nx": cell.nx,
        "m": cell.m,
        "w": cell.n_wrench,
        "n_params": cell.n_params,
        "param_names": list(sys.param_names),
        "param_sets": param_sets,
        "configuration": sys.extra["cell"]["configuration"],
        "velocity": sys.extra["cell"]["velocity"],
        "x_nominal": [CCode(c_double(v)) for v in cell.x_nominal],
        "kernels": list(kernels.values()),
        "functions": functions,
        "controllers": controllers,
        "simulators": simulators(prefix),
        "max_gains": max(r["gains"] for r in simulators(prefix)),
        "gravity": CCode(c_double(sys.gravity)),
        "closure_tol": CCode(c_double(CLOSURE_TOL)),
    }


RENDERED = (
    ("cell.h.jinja", "{prefix}.h"),
    ("cell.c.jinja", "{prefix}.c"),
    ("cell_example.c.jinja", "example.c"),
    ("Makefile.jinja", "Makefile"),
    ("cell_README.md.jinja", "README.md"),
)


def render_cell(sys: DerivedSystem, folder: Path) -> dict[str, Any]:
    """Write the cell's C into ``folder``; return what model.json records."""
    ctx = escape_context(cell_context(sys))  # names and titles from the file reach the C escaped
    env = environment()
    folder.mkdir(parents=True, exist_ok=True)
    prefix = ctx["prefix"]
    for template, target in RENDERED:
        (folder / target.format(prefix=prefix)).write_text(env.get_template(template).render(ctx))
    return {
        "prefix": prefix,
        "form": "casadi",
        "header": f"{FOLDER}/{prefix}.h",
        "source": f"{FOLDER}/{prefix}.c",
        "operations": {k.name: k.ops for k in ctx["kernels"]},
    }


def emit(sys: DerivedSystem, folder: Path) -> dict[str, Any]:
    """The generate step's emitter for a cell: ``folder`` is ``<out>/<system>``."""
    return render_cell(sys, folder / FOLDER)
