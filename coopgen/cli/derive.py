"""``coopgen derive FILE... --out DIR``: derive descriptions (TOML, or URDF) into ``DIR/<name>/``.

Each system's folder gets its CasADi Functions, its C, ``model.json`` and a copy of the normalised
description; nothing else in ``DIR`` is touched. Progress is printed per stage, and the time per
stage at the end. Needs the ``derive`` extra (sympy, jinja2): ``pip install 'coopgen[derive]'``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..errors import InputError
from .arguments import output_folder
from .urdf_options import add_options, locks


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "derive", help="derive your own robot: TOML or URDF in, a loadable system out", description=__doc__
    )
    p.add_argument("files", nargs="+", type=Path, help="description files (.toml or .urdf)")
    p.add_argument("--out", type=output_folder, required=True, help="the folder to write DIR/<name>/ into")
    p.add_argument("--fresh", action="store_true", help="derive even what is up to date in --out")
    add_options(p)
    p.set_defaults(run=run)


def _generate():  # noqa: ANN202 - the derivation's entry point, imported only when asked for
    try:
        from coopgen_derive.generate import generate
    except ImportError as exc:
        raise InputError(
            f"coopgen derive needs the derive extra (sympy, jinja2): pip install 'coopgen[derive]' ({exc})"
        ) from None
    return generate


def run(args: argparse.Namespace) -> int:
    generate = _generate()
    from coopgen_derive.generate import UrdfSelection
    from coopgen_derive.stages import StageTimes, recording

    urdfs = [f for f in args.files if f.suffix.lower() == ".urdf"]
    if args.name is not None and len(urdfs) != 1:
        raise InputError(f"--name {args.name!r}: names one URDF's system; {len(urdfs)} URDF files are given")
    selection = UrdfSelection(args.base, args.tip, locks(args.lock), args.name)

    for f in args.files:
        if not f.is_file():
            raise InputError(f"{f}: no such description file")
    out: Path = args.out
    t0 = time.perf_counter()
    times = StageTimes(on_start=lambda name: print(f"  {name} ...", file=sys.stderr, flush=True))
    with recording(times):
        timings = generate(
            out,
            list(args.files),
            fresh=args.fresh,
            log=lambda line: print(line, file=sys.stderr),
            urdf=selection,
        )
    print(
        f"wrote {', '.join(sorted(timings)) or 'nothing new'} into {out} in {time.perf_counter() - t0:.1f} s"
    )
    if times.seconds:
        print(f"stages: {times.summary()}")
    print(f"load it with coopgen.load_model({str(out / '<name>')!r}) or COOPGEN_PATH={out}")
    return 0
