"""``coopgen`` command line."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .model import available_models, load_model


def _info(args: argparse.Namespace) -> int:
    model = load_model(args.system)
    print(f"{model.name}: {model.n} joints, {model.n_params} parameters {model.param_names}")
    print("base (identifiable) parameters:")
    for expr in model.base_parameters:
        print(f"  {expr}")
    q = np.array([0.3, 0.5, -0.7])[: model.n]
    qd = np.array([0.1, -0.2, 0.3])[: model.n]
    print(f"at q = {q.tolist()}, q' = {qd.tolist()}, pi = nominal:")
    with np.printoptions(precision=6, suppress=True):
        print("H =\n", model.H(q))
        print("C q' =", model.C(q, qd) @ qd)
        print("G =", model.G(q))
        print("tool =", model.tool_position(q))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="coopgen", description="coopgen runtime")
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="summarise a generated system")
    info.add_argument("system", choices=available_models() or None)
    info.set_defaults(run=_info)
    from .commands import add_parsers

    add_parsers(sub)  # simulate, reproduce
    args = parser.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
