"""``python -m coopgen_derive.generate``: derive every description in ``derivation/models`` and write
``generated/``.

Everything is written into a fresh sibling folder first and swapped in only when all systems
succeeded, so a failed run leaves the previous ``generated/`` as it was.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from .derive.closed_chain import derive_cooperative
from .derive.system import DerivedSystem, derive_arm
from .describe.arm import load_arm
from .describe.fields import DescriptionError
from .describe.files import description_kind
from .emit.c import render as emit_c
from .emit.casadi import functions as emit_casadi
from .paper import errata

ROOT = Path(__file__).resolve().parent.parent
MODELS = Path(__file__).resolve().parent / "models"

# Emitters run per system after the CasADi functions; each writes into the system's folder and
# returns metadata to record. Later stages (C sources, errata) append themselves here.
Emitter = Callable[[DerivedSystem, Path], dict]
EMITTERS: list[tuple[str, Emitter]] = [("casadi", emit_casadi.emit), ("c", emit_c.emit)]
# Steps that run once after every system is written, with all derived systems and the output root
# (the C example and Makefile in c/ cover every system).
Finisher = Callable[[dict[str, DerivedSystem], Path], None]
FINISHERS: list[tuple[str, Finisher]] = [("c", emit_c.finish), ("errata", errata.finish)]


def _relative(path: Path) -> str:
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return path.as_posix()


def derive(path: Path, derived: dict[str, DerivedSystem]) -> DerivedSystem:
    """Derive one description; ``derived`` holds the systems derived so far (cooperative systems
    reuse their arms)."""
    if description_kind(path) == "arm":
        return derive_arm(load_arm(path), _relative(path))
    return derive_cooperative(path, _relative(path), derived)


def _ordered(paths: list[Path]) -> list[Path]:
    """Arms before the cooperative systems that use them."""

    return sorted(paths, key=lambda p: (description_kind(p) != "arm", p.name))


def write_system(sys_: DerivedSystem, folder: Path) -> dict:
    folder.mkdir(parents=True)
    meta = sys_.metadata()
    meta["functions"] = {}
    for label, emitter in EMITTERS:
        meta["functions" if label == "casadi" else label] = emitter(sys_, folder)
    (folder / "model.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return meta


def generate(out: Path, models: list[Path], log=print) -> None:
    out = out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    staging.chmod(0o755)
    try:
        derived: dict[str, DerivedSystem] = {}
        index = {}
        for path in _ordered(models):
            t0 = time.perf_counter()
            sys_ = derive(path, derived)
            if sys_.name in derived:
                raise DescriptionError(f"{path}: field 'name' = {sys_.name!r}: another description has it")
            derived[sys_.name] = sys_
            write_system(sys_, staging / sys_.name)
            index[sys_.name] = {"kind": sys_.kind, "source": sys_.source, "source_sha256": sys_.source_sha256}
            seconds = time.perf_counter() - t0
            log(f"  {sys_.name:<14} {sys_.kind:<12} n={sys_.n} p={len(sys_.pi)}  {seconds:6.1f} s")
        for _label, finisher in FINISHERS:
            finisher(derived, staging)
        (staging / "index.json").write_text(json.dumps(index, indent=2, sort_keys=True) + "\n")
        (staging / "README.md").write_text(
            "# generated/\n\nWritten by `make generate` from `derivation/models/`; do not edit.\n"
            "Each folder is one system: `model.json` (parameters, base parameters, operation counts)\n"
            "and one saved CasADi `Function` per `*.casadi` file.\n"
        )
        _swap(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _swap(staging: Path, out: Path) -> None:
    old = out.with_name(f".{out.name}.old-{os.getpid()}")
    if out.exists():
        out.rename(old)
    staging.rename(out)
    shutil.rmtree(old, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m coopgen_derive.generate", description=__doc__)
    parser.add_argument("--out", type=Path, default=ROOT / "generated")
    parser.add_argument("models", nargs="*", type=Path, help="description files (default: all)")
    args = parser.parse_args(argv)
    models = args.models or sorted(MODELS.glob("*.toml"))
    t0 = time.perf_counter()
    try:
        generate(args.out, models)
    except DescriptionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        print(f"generate failed; {args.out} is unchanged", file=sys.stderr)
        return 2
    print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
