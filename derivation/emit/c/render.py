"""DerivedSystem -> standalone C99: one header and one source per system, rendered from the jinja2
templates in ``templates/``, plus an example ``main.c`` and a ``Makefile`` for all systems.

Every system gets straight-line kernels (``kernels.py``) and public functions that check their
inputs, compute sin/cos once, call the kernels and write the outputs. The files carry a banner
naming the description and its sha256, never a time: regenerating from the same description gives
the same bytes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2

from ...derive.system import DerivedSystem
from .kernels import KERNELS, casadi_kernels, form_of, sympy_kernels
from .printer import c_double, ops_summary, wrap_declaration

TEMPLATES = Path(__file__).resolve().parent / "templates"


FOLDER = "c"  # generated/c/<system>/ holds a system's C; generated/c/ the example and Makefile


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


# --- rendering -------------------------------------------------------------------------------
def c_size(arg: Arg, N: str, P: str) -> str:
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
                    "size": c_size(a, N, P),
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
    param_sets = [{"name": k, "numbers": [c_double(x) for x in v]} for k, v in sys.param_sets.items()]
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
        "gravity": c_double(sys.gravity),
    }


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
                "q": [c_double(x) for x in example_state(sys)],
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

