"""``coopgen import robot.urdf -o robot.toml``: the TOML description of a URDF's arm, the place to
add parameter sets and named quantities. Deriving it gives the same system as deriving the URDF.
Needs the ``derive`` extra."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from .urdf_options import add_options, locks


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("import", help="write the TOML description of a URDF's arm", description=__doc__)
    p.add_argument("urdf", type=Path, help="the URDF file")
    p.add_argument("-o", "--output", type=Path, required=True, help="the TOML file to write")
    add_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    try:
        from coopgen_derive.describe.toml_export import description_to_toml
        from coopgen_derive.generate import UrdfSelection
    except ImportError as exc:
        raise InputError(
            f"coopgen import needs the derive extra: pip install 'coopgen[derive]' ({exc})"
        ) from None
    out: Path = args.output
    if out.exists() and out.is_dir():
        raise InputError(f"-o {out}: is a folder; give the TOML file's path")
    if not out.parent.is_dir():
        raise InputError(f"-o {out}: the folder {out.parent} does not exist")
    arm = UrdfSelection(args.base, args.tip, locks(args.lock), args.name).load(args.urdf)
    text = description_to_toml(arm)
    tmp = out.with_name(f".{out.name}.new")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out)
    print(f"wrote {out}: {arm.name}, {arm.n} joints, {10 * arm.n} standard parameters")
    return 0
