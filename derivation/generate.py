"""``python -m coopgen_derive.generate [--out DIR] [FILE ...]``: derive descriptions and write
their systems.

Without files: every description in ``derivation/models`` into the repository's ``generated/``,
which then holds exactly those systems. With files: those systems only, into ``--out``; other
systems there are left as they are. A system whose inputs (its description files, the derivation's
own sources and the versions of its tools) hash as recorded in ``index.json`` is not derived
again, unless ``--fresh``. Writing is crash-safe (``output.py``): a failure or a kill at any moment
leaves every system folder either as it was or as it is now, never half-written.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from .derive.closed_chain import derive_cooperative
from .derive.object_cell import derive_cell
from .derive.system import DerivedSystem, derive_arm, with_lagrangian
from .describe.arm import ArmDescription, load_arm
from .describe.cell import load_cell
from .describe.fields import DescriptionError
from .describe.files import description_kind, read_toml
from .describe.urdf import load_urdf
from .describe.urdf_reference import PackageMissing, load_urdf_reference
from .emit.c import cell as emit_cell_c
from .emit.c import render as emit_c
from .emit.casadi import functions as emit_casadi
from .output import Fault, install_folder, no_fault, recover, remove_folder, staging_folder, write_file
from .paper import errata
from .stages import stage

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MODELS = HERE / "models"
INDEX = "index.json"

# Emitters run per system after the CasADi functions; each writes into the system's folder and
# returns metadata to record.
Emitter = Callable[[DerivedSystem, Path], dict]


def emit_c_of(sys_: DerivedSystem, folder: Path) -> dict:
    """A system's standalone C (a cell's has its own API: coopgen.contract, kind "cell")."""
    return (emit_cell_c.emit if sys_.kind == "cell" else emit_c.emit)(sys_, folder)


EMITTERS: list[tuple[str, Emitter]] = [("casadi", emit_casadi.emit), ("c", emit_c_of)]
# Steps that see each derived system before it is written (a system may gain functions).
Hook = Callable[[DerivedSystem], None]
HOOKS: list[Hook] = [errata.add_printed_regressor]
# Steps that run once after the systems are written: (function, the system it depends on, the
# root files it writes). It runs when that system was derived in this run.
Finisher = Callable[[dict[str, DerivedSystem], Path], None]
FINISHERS: list[tuple[Finisher, str, tuple[str, ...]]] = [(errata.finish, errata.SYSTEM, errata.OUTPUTS)]
TOOLS = ("sympy", "casadi", "jinja2")  # pinned by pyproject.toml, so the digest is the same everywhere
README = (
    "# generated/\n\nWritten by `make generate` from `derivation/models/`; do not edit.\n"
    "Each folder is one system: `model.json` (parameters, base parameters, operation counts),\n"
    "one saved CasADi `Function` per `*.casadi` file, and `c/`, its standalone C.\n"
)


def display_name(path: Path) -> str:
    """How generated files name a description: relative to the repository for the shipped ones,
    the file name for a user's (so no machine's folders end up in generated code)."""
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return path.name


@dataclass(frozen=True)
class UrdfSelection:
    """Which chain of a URDF to derive (``coopgen derive --base --tip --lock --name``)."""

    base: str | None = None
    tip: str | None = None
    locks: tuple[tuple[str, float], ...] = ()
    name: str | None = None

    def load(self, path: Path) -> ArmDescription:
        return load_urdf(path, self.base, self.tip, dict(self.locks), self.name)


def is_urdf(path: Path) -> bool:
    return path.suffix.lower() == ".urdf"


def kind_of(path: Path) -> str:
    return "arm" if is_urdf(path) else description_kind(path)


def derive(path: Path, derived: dict[str, DerivedSystem], urdf: UrdfSelection | None = None) -> DerivedSystem:
    """Derive one description (TOML, or URDF with the chain ``urdf`` selects); ``derived`` holds the
    systems derived so far (cooperative systems reuse their arms)."""
    if is_urdf(path):
        return derive_arm((urdf or UrdfSelection()).load(path))
    kind = kind_of(path)
    if kind == "urdf":  # a URDF an installed package ships, and the chain to take
        ref = load_urdf_reference(path)
        return derive_arm(UrdfSelection(ref.base, ref.tip, ref.locks, ref.name).load(ref.locate()))
    if kind == "arm":
        return derive_arm(load_arm(path))
    if kind == "cooperative":
        return derive_cooperative(path, derived)
    if kind == "cell":
        return derive_cell(path, derived)
    raise DescriptionError(f"{path}: field 'kind' = {kind!r}: expected 'arm', 'cooperative' or 'cell'")


def ordered(paths: list[Path]) -> list[Path]:
    """Arms before the cooperative systems and cells that use them."""
    return sorted(paths, key=lambda p: (kind_of(p) in ("cooperative", "cell"), p.name))


def derivation_digest() -> str:
    """A hash of everything besides the description that decides what generation writes."""
    h = hashlib.sha256()
    runtime = ROOT / "coopgen"
    sources = sorted(
        p for p in HERE.rglob("*") if p.suffix in (".py", ".jinja") and "notebooks" not in p.parts
    )
    sources += [runtime / "contract.py", runtime / "schema.py", runtime / "ik.py"]
    sources += sorted((runtime / "control").glob("*.py"))
    for p in sources:
        if p.is_file():
            h.update(p.relative_to(ROOT).as_posix().encode() + b"\0" + p.read_bytes())
    for tool in TOOLS:
        h.update(f"{tool}=={metadata.version(tool)}".encode())
    return h.hexdigest()


def inputs_digest(path: Path, derivation: str, urdf: UrdfSelection | None = None) -> str:
    """The hash of a description, the arm descriptions it names, the chain selection of a URDF,
    and the derivation."""
    h = hashlib.sha256(derivation.encode())
    h.update(path.read_bytes())
    if is_urdf(path):
        h.update(repr(urdf or UrdfSelection()).encode())
        return h.hexdigest()
    if kind_of(path) == "urdf":
        h.update(load_urdf_reference(path).locate().read_bytes())
        return h.hexdigest()
    if kind_of(path) == "cell":
        for file in load_cell(path).files():
            h.update(file.read_bytes())
        return h.hexdigest()
    if kind_of(path) == "cooperative":
        arms = read_toml(path)[0].get("arms", [])
        for arm in arms if isinstance(arms, list) else []:
            file = arm.get("description") if isinstance(arm, dict) else None
            if isinstance(file, str) and (path.parent / file).is_file():
                h.update((path.parent / file).read_bytes())
    return h.hexdigest()


def write_system(sys_: DerivedSystem, folder: Path) -> dict:
    for name, text in sys_.description_files.items():
        (folder / name).write_text(text, encoding="utf-8")
    meta = sys_.metadata()
    meta["functions"] = {}
    for label, emitter in EMITTERS:
        with stage(f"emit {label}"):
            meta["functions" if label == "casadi" else label] = emitter(sys_, folder)
    (folder / "model.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return meta


def _read_index(out: Path) -> dict:
    try:
        data = json.loads((out / INDEX).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _arms_of(sys_: DerivedSystem, derived: dict[str, DerivedSystem]) -> None:
    """A finisher reads a cooperative system's arms in their Lagrangian forms: derive any this run
    reused, and give those it derived their Lagrangian forms."""
    for arm in sys_.extra.get("cooperative", {}).get("arms", []):
        if arm["system"] not in derived and sys_.path is not None:
            path = sys_.path.parent / arm["description"]
            derived[arm["system"]] = derive(path, derived)
        derived[arm["system"]] = with_lagrangian(derived[arm["system"]])


def generate(
    out: Path,
    models: list[Path],
    every: bool = False,
    fresh: bool = False,
    log=print,
    fault: Fault = no_fault,
    urdf: UrdfSelection | None = None,
) -> dict[str, float]:
    """Derive ``models`` into ``out`` (a URDF among them with the chain ``urdf`` selects).
    ``every``: ``out`` is to hold exactly these systems (stale ones are removed). Returns the
    seconds each derived system took (reused ones are absent)."""
    out = out.resolve()
    for line in recover(out):
        log(f"  {line}")
    old_index = {} if fresh else _read_index(out)
    digest = derivation_digest()
    index = {} if every else dict(old_index)
    derived: dict[str, DerivedSystem] = {}
    timings: dict[str, float] = {}
    staged: list[tuple[Path, Path]] = []
    try:
        for path in ordered(models):
            try:
                inputs = inputs_digest(path, digest, urdf)
            except PackageMissing as exc:
                if _name_in(old_index, path) is None:
                    raise
                log(f"  {_name_in(old_index, path)}: kept as generated before ({exc})")
                continue
            t0 = time.perf_counter()
            sys_ = derive_or_reuse(path, inputs, old_index, out, derived, urdf)
            if sys_ is None:
                continue
            folder = staging_folder(out, sys_.name)
            staged.append((folder, out / sys_.name))
            write_system(sys_, folder)
            fault(f"staged {sys_.name}")
            index[sys_.name] = {
                "kind": sys_.kind,
                "source": display_name(path),
                "source_sha256": sys_.source_sha256,
                "inputs_sha256": inputs,
            }
            timings[sys_.name] = time.perf_counter() - t0
            seconds = timings[sys_.name]
            log(f"  {sys_.name:<14} {sys_.kind:<12} n={sys_.n} p={len(sys_.pi)}  {seconds:6.1f} s")
        for path in models:  # the systems that were up to date keep their index entries
            name = _name_in(old_index, path)
            if name is not None and name not in index:
                index[name] = old_index[name]
        for staged_folder, target in staged:
            install_folder(staged_folder, target, fault)
        staged = []
        _finish(out, derived, fault)
        if every:
            for stale in sorted(set(old_index) - set(index)):
                if (out / stale).is_dir():
                    remove_folder(out / stale, fault)
            write_file(out / "README.md", README, fault)
        write_file(out / INDEX, json.dumps(index, indent=2, sort_keys=True) + "\n", fault)
    finally:
        for staged_folder, _ in staged:
            shutil.rmtree(staged_folder, ignore_errors=True)
    return timings


def _name_in(index: dict, path: Path) -> str | None:
    for name, entry in index.items():
        if isinstance(entry, dict) and entry.get("source") == display_name(path):
            return name
    return None


def derive_or_reuse(
    path: Path,
    inputs: str,
    old_index: dict,
    out: Path,
    derived: dict[str, DerivedSystem],
    urdf: UrdfSelection | None = None,
) -> DerivedSystem | None:
    """The derived system, or None when ``out`` already holds it for these inputs."""
    name = _name_in(old_index, path)
    fresh = name is not None and old_index[name].get("inputs_sha256") == inputs
    if fresh and (out / name / "model.json").is_file():
        return None
    sys_ = derive(path, derived, urdf)
    if sys_.name in derived:
        raise DescriptionError(f"{path}: field 'name' = {sys_.name!r}: another description has it")
    derived[sys_.name] = sys_
    for hook in HOOKS:
        hook(sys_)
    return sys_


def _finish(out: Path, derived: dict[str, DerivedSystem], fault: Fault) -> None:
    for finisher, system, outputs in FINISHERS:
        if system not in derived:
            continue
        _arms_of(derived[system], derived)
        staged = staging_folder(out, f"finish-{system}")
        try:
            finisher(derived, staged)
            for name in outputs:
                write_file(out / name, (staged / name).read_text(), fault)
        finally:
            shutil.rmtree(staged, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m coopgen_derive.generate", description=__doc__)
    in_checkout = (ROOT / "pyproject.toml").is_file() and (ROOT / "generated").is_dir()
    parser.add_argument("--out", type=Path, default=ROOT / "generated" if in_checkout else None)
    parser.add_argument("--fresh", action="store_true", help="derive every system, even unchanged ones")
    parser.add_argument("models", nargs="*", type=Path, help="description files (default: all shipped)")
    args = parser.parse_args(argv)
    if args.out is None:
        parser.error("--out is required outside a coopgen checkout")
    every = not args.models
    models = args.models or sorted(MODELS.glob("*.toml"))
    t0 = time.perf_counter()
    try:
        timings = generate(args.out, models, every=every, fresh=args.fresh)
    except DescriptionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        print(f"generate failed; {args.out} is unchanged", file=sys.stderr)
        return 2
    reused = len(models) - len(timings)
    note = f" ({reused} up to date)" if reused else ""
    print(f"wrote {args.out} in {time.perf_counter() - t0:.1f} s{note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
