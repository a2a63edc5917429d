"""Where generated systems are found.

A system is a folder holding ``model.json`` (and its CasADi Functions and C). ``load_model`` takes
such a folder's path, or a name looked up in order in:

1. the folders listed in ``$COOPGEN_PATH`` (separated by ``os.pathsep``, ``:`` on POSIX), each
   holding system folders, e.g. the ``--out`` folder of ``coopgen derive``;
2. the systems that ship with coopgen (the repository's ``generated/``, installed as
   ``coopgen/systems``).

The first folder that has the name wins, so a user's own system can shadow a shipped one.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV_PATH = "COOPGEN_PATH"
MODEL_FILE = "model.json"


def shipped_root() -> Path | None:
    """The shipped systems: ``coopgen/systems`` in an installed wheel, ``generated/`` in a checkout."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "systems", here.parent / "generated"):
        if (candidate / "index.json").is_file():
            return candidate
    return None


def search_roots() -> list[Path]:
    """The folders searched for system names, in order."""
    roots = [Path(p) for p in os.environ.get(ENV_PATH, "").split(os.pathsep) if p.strip()]
    shipped = shipped_root()
    if shipped is not None:
        roots.append(shipped)
    return roots


def available_systems() -> dict[str, Path]:
    """Every system name that resolves, with its folder (the first root that has it)."""
    found: dict[str, Path] = {}
    for root in search_roots():
        if not root.is_dir():
            continue
        for model in sorted(root.glob(f"*/{MODEL_FILE}")):
            found.setdefault(model.parent.name, model.parent)
    return found


def find_system(name_or_path: str | os.PathLike[str]) -> Path:
    """The folder of a system given by name or by the path of its folder; ``ValueError`` (naming
    what was searched) when there is none."""
    text = os.fspath(name_or_path)
    as_path = Path(text)
    if (as_path / MODEL_FILE).is_file():
        return as_path
    systems = available_systems()
    if text in systems:
        return systems[text]
    looks_like_path = os.sep in text or text.startswith(".") or as_path.exists()
    searched = (
        ", ".join(str(r) for r in search_roots()) or "nothing (no shipped systems, $COOPGEN_PATH unset)"
    )
    if looks_like_path:
        raise ValueError(f"system {text!r}: no {MODEL_FILE} in that folder")
    raise ValueError(
        f"system {text!r}: not found in {searched}; available: {', '.join(sorted(systems)) or 'none'}"
    )
