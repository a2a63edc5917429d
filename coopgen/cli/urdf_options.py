"""The options that select a chain of a URDF, shared by ``coopgen derive`` and ``coopgen import``."""

from __future__ import annotations

import argparse
import math

from ..errors import InputError


def add_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("URDF files")
    g.add_argument("--base", metavar="LINK", help="the chain starts at this link (default: the root)")
    g.add_argument("--tip", metavar="LINK", help="and ends at this link (default: the end of the one chain)")
    g.add_argument(
        "--lock",
        metavar="JOINT=VALUE",
        action="append",
        default=[],
        help="freeze a joint (rad or m), e.g. a gripper's finger; repeatable",
    )
    g.add_argument("--name", help="the system's name (default: the URDF's robot name, in lower case)")


def locks(items: list[str]) -> tuple[tuple[str, float], ...]:
    """``["finger=0.02", ...]`` as ((joint, value), ...); one-line errors naming the option."""
    out = []
    for item in items:
        joint, sep, value = item.partition("=")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not sep or not joint.strip() or not math.isfinite(number):
            raise InputError(f"--lock {item!r}: expected JOINT=VALUE with a finite value (rad or m)")
        out.append((joint.strip(), number))
    return tuple(out)
