"""``coopgen derive FILE... --out DIR``: derive descriptions (TOML, or URDF) into ``DIR/<name>/``.

Each system's folder gets its CasADi Functions, its C, ``model.json``, a copy of the normalised
description and ``scenario.toml``, a default scenario computed from the model (a start for tuning,
not tuned: ``coopgen simulate DIR/<name>/scenario.toml``); nothing else in ``DIR`` is touched.
Progress is printed per stage, and the time per stage at the end. Needs the ``derive`` extra
(sympy, jinja2): ``pip install 'coopgen[derive]'``.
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
    write_scenarios(out, sorted(timings))
    if times.seconds:
        print(f"stages: {times.summary()}")
    print(f"load it with coopgen.load_model({str(out / '<name>')!r}) or COOPGEN_PATH={out}")
    return 0


def write_scenarios(out: Path, names: list[str]) -> None:
    """A default scenario in each system folder just written (and in any that lacks one)."""
    from ..model import load_model
    from ..scenario import write_default_scenario
    from ..scenario.defaults import FILE

    for folder in sorted(p.parent for p in out.glob("*/model.json")):
        if folder.name not in names and (folder / FILE).is_file():
            continue
        model = load_model(folder)
        try:
            write_default_scenario(model)
        except ValueError as exc:  # a model with no default path: the system is still usable
            print(f"  {folder.name}: no default scenario ({exc})", file=sys.stderr)
            continue
        print(f"  {folder.name}: default scenario {folder / FILE} (a start for tuning, not tuned)")
