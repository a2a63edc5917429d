"""The template context of a cell's whole-run simulators, ``<prefix>_object_simulate_<law>``
(``templates/cell_simulate.c.jinja``): for each law, its arguments as the contract declares them
(``coopgen.objectspace.control.object_simulation``) and where each of its kernels' arguments
comes from. The step kernel writes its outputs into one buffer (F first, then the step's other
outputs, the state's rate and the signals the step does not return), so the loop reads F, the
rate and every logged signal at an offset of that buffer.
"""

from __future__ import annotations

from typing import Any

from coopgen.contract import c_dim
from coopgen.control import CONTROLLERS, Controller
from coopgen.objectspace.control import REFERENCE_INPUTS, object_simulation, object_step, step_table

from .cell_controllers import step_extras
from .printer import CCode
from .render import argument_context, c_signature


def _outputs(law: type[Controller]) -> list[dict[str, Any]]:
    """The step kernel's outputs in order, each with its length and offset in the buffer."""
    spec, table = object_step(law), step_table(law)
    sizes = [(o, table[o].c_length()) for o in spec.outputs] + [(n, c_dim(s)) for n, s in step_extras(law)]
    out, offset = [], []
    for name, size in sizes:
        out.append({"name": name, "length": CCode(size), "offset": CCode(" + ".join(offset) or "0")})
        offset.append(size)
    return out


def simulator(prefix: str, law: type[Controller]) -> dict[str, Any]:
    """Everything ``cell_simulate.c.jinja`` needs for ``law``'s simulator."""
    spec, table = object_simulation(law)
    step = object_step(law)
    args = [argument_context(a, k, a.name in spec.outputs) for k, a in enumerate(spec.args(table), start=1)]
    position = {a["name"]: a for a in args}
    state = law.state.name if law.state is not None else None
    own, gains = [], 0
    for name in step.inputs[len(REFERENCE_INPUTS) :]:
        entry = dict(position[name])
        entry["state"] = name == state
        if not entry["state"]:
            entry["gain"], gains = gains, gains + 1
        own.append(entry)
    outputs = _outputs(law)
    where = {o["name"]: o for o in outputs}
    logged = [
        {"log": f"log_{s.name}", "length": CCode(c_dim(s.size)), "offset": where[s.name]["offset"]}
        for s in law.signals
    ]
    return {
        "name": spec.name,
        "tag": f"run_{law.name}",
        "signature": CCode(c_signature(prefix, spec, table)),
        "summary": CCode(spec.summary),
        "args": args,
        "pos": {a["name"]: a["position"] for a in args},
        "own": own,
        "gains": max(gains, 1),
        "state": {"name": state, "length": CCode(c_dim(law.state.size))} if state else None,
        "rate_offset": where["rate"]["offset"] if state else None,
        "outputs": outputs,
        "width": CCode(" + ".join(o["length"] for o in outputs)),
        "logged": logged,
        "step_kernel": step.name,
        "lyapunov_kernel": f"{step.name}_lyapunov",
        "project_kernel": f"{step.name}_project" if state else None,
    }


def simulators(prefix: str) -> list[dict[str, Any]]:
    return [simulator(prefix, law) for law in CONTROLLERS.values()]
