"""The controller steps of a cell's C: every law of ``coopgen.control`` in object space
(``coopgen.objectspace.control``), each one kernel printed from the CasADi graph of the law's own
code (written once over ``ops``, here CasADi SX with every gain a symbol), fed with the arms'
joints like the other kernels.

A flag argument (the robust law's norm bound) selects between the law's two forms inside the
kernel; a nullable input (the adaptive law's projection box) is given as -HUGE_VAL and +HUGE_VAL
by the public function when it is NULL, where the projection never acts.

A law's step kernel also gives what its whole-run simulator needs besides the step's outputs (the
state's rate, the signals the step does not return), so the law is printed once; the simulator
adds two small kernels per law: its Lyapunov function (with Lambda at the plant's parameters) and
the projection of its state.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import casadi as ca
import numpy as np

from coopgen.control import CASADI, CONTROLLERS, Controller
from coopgen.objectspace.control import REFERENCE_INPUTS, ObjectSpace, object_step, step_table

from ...derive.object_space import Cell, dynamics, motions, regressor
from .kernels import Kernel


def symbolic_law(law: type[Controller], values: dict[str, ca.SX], flag: bool | None) -> Controller:
    """``law`` with its gains and parameters the symbols of its step's arguments; its flag field
    (if it has one) is ``flag``."""
    fields = {f.name: f for f in dataclasses.fields(law)}
    kwargs: dict[str, Any] = {}
    for arg, sym in values.items():
        name = "lam" if arg == "lambda" else arg
        if name in fields:
            spec = law.step_args.get(arg)
            kwargs[name] = flag if spec is not None and spec.flag else sym
    for name, f in fields.items():
        if name not in kwargs and f.default is dataclasses.MISSING:
            kwargs[name] = 0.0  # the initial state: not part of a step
    return law(**kwargs)


def step_extras(law: type[Controller]) -> list[tuple[str, str]]:
    """The step kernel's outputs after the step's own: (name, length in "n" or "p"); "rate" is
    the state's rate."""
    spec = object_step(law)
    extras = [("rate", law.state.size)] if law.state is not None else []
    return extras + [(s.name, s.size) for s in law.signals if s.name not in spec.outputs]


def controller_kernels(cell: Cell, q_arms: ca.SX, qs: list[ca.SX], kernel) -> dict[str, Kernel]:
    """For each law: its step kernel, its Lyapunov and (with a state) projection kernels."""
    sizes = {"n": cell.n, "p": cell.n_params, "nx": cell.nx, "m": cell.m, "nw": cell.n_wrench}
    out = {}
    for law in CONTROLLERS.values():
        spec, table = object_step(law), step_table(law)
        syms = {
            a: ca.SX.sym(a, int(np.prod(table[a].size(sizes))) if not table[a].flag else 1)
            for a in spec.inputs
        }
        flags = [a for a in spec.inputs if table[a].flag]

        def regress(x: Any, xi: Any, v: Any, a: Any) -> Any:
            return regressor(cell, x, motions(cell, x, qs, xi), xi, v, a)

        variants, laws = [], []
        ref = (syms["x_des"], syms["xi_des"], syms["xidot_des"])
        state = syms[law.state.name] if law.state is not None else ca.SX(0, 1)
        for flag in [False, True] if flags else [None]:
            ctrl = ObjectSpace(symbolic_law(law, syms, flag))
            result = ctrl.control(CASADI, regress, syms["x"], syms["xi"], ref, state)
            extras = ([result.rate] if law.state is not None else []) + [
                result.signals[name] for name, _ in step_extras(law) if name != "rate"
            ]
            variants.append((*ctrl.step_outputs(result), *extras))
            laws.append(ctrl)
        outputs = variants[0]
        if flags:
            on = syms[flags[0]] != 0
            outputs = tuple(ca.if_else(on, b, a) for a, b in zip(variants[0], variants[1]))
        names = list(spec.outputs) + [name for name, _ in step_extras(law)]
        ins = [(a, syms[a]) for a in spec.inputs] + [("q_arms", q_arms)]
        out[spec.name] = kernel(spec.name, ins, list(zip(names, outputs)))
        plant_pi = ca.SX.sym("plant_pi", cell.n_params)
        arms = motions(cell, syms["x"], qs, syms["xi"])
        Lam = dynamics(cell, syms["x"], arms, syms["xi"], plant_pi)["Lambda"]
        V = laws[0].lyapunov(CASADI, Lam, syms["x"], syms["xi"], ref, state, plant_pi)
        ins = [(a, syms[a]) for a in spec.inputs] + [("plant_pi", plant_pi), ("q_arms", q_arms)]
        out[f"{spec.name}_lyapunov"] = kernel(f"{spec.name}_lyapunov", ins, [("V", V)])
        if law.state is not None:
            own = [(a, syms[a]) for a in spec.inputs[len(REFERENCE_INPUTS) :]]
            projected = laws[0].project(CASADI, state)
            out[f"{spec.name}_project"] = kernel(f"{spec.name}_project", own, [("projected", projected)])
    return out
