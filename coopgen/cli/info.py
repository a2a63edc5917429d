"""``coopgen info SYSTEM``: a system's parameters, base parameters and one evaluation."""

from __future__ import annotations

import argparse

import numpy as np

from ..model import load_model


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="summarise a generated system", description=__doc__)
    p.add_argument("system", help="a system name (see `coopgen info --list`) or the path of its folder")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    model = load_model(args.system)
    size = (
        f"x {model.nx} / xi {model.n} coordinates (the object's pose, postures), {model.m} arm joints"
        if model.kind == "cell"
        else f"{model.n} joints"
    )
    print(f"{model.name} ({model.kind}, {model.folder}): {size}, {model.n_params} parameters")
    print(f"parameters: {', '.join(model.param_names)}")
    print(f"parameter sets: {', '.join(model.param_sets)}")
    print(f"base (identifiable) parameters ({len(model.base_parameters)}):")
    for expr in model.base_parameters:
        print(f"  {expr}")
    q = model.q_nominal
    qd = np.resize([0.1, -0.2, 0.3], model.n)
    print(f"at q = {np.round(q, 6).tolist()}, q' = {qd.tolist()}, pi = nominal:")
    with np.printoptions(precision=6, suppress=True):
        print("H =\n", model.H(q))
        print("C q' =", model.C(q, qd) @ qd)
        print("G =", model.G(q))
        if model.kind == "cell":  # object-space coordinates: the arms' joints instead of a tool
            print("arm joints =", [a.round(6).tolist() for a in model.arm_configurations(q)])
        else:
            print("tool =", model.tool_position(q))
    return 0
