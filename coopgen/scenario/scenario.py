"""A scenario: everything one closed-loop run needs, as plain data checked against the schema.

``Scenario.load(FILE)`` reads a TOML file, ``save`` writes it back (reading that gives the same
scenario), ``with_values(["adaptive.kd=[1, 2, 3]", ...])`` applies ``--set`` assignments. A
relative ``system`` path ("." or "../my-arm") is taken from the scenario file's folder, so a
folder written by ``coopgen derive`` carries a scenario that finds its own system.
"""

from __future__ import annotations

import copy
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import schema
from .schema import ScenarioError
from .toml_write import dumps

HEADER = "coopgen scenario: run it with `coopgen simulate FILE [--set key=value ...]`."


@dataclass
class Scenario:
    """A checked scenario. ``source`` names it in errors; ``folder`` anchors a relative system."""

    data: dict[str, Any]
    source: str = "scenario"
    folder: Path | None = None
    header: str = field(default=HEADER, compare=False)

    def __post_init__(self) -> None:
        schema.check(self.data, self.source)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and self.data == other.data

    # --- files ---------------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Scenario:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ScenarioError(f"{path}: cannot read the scenario ({exc.strerror or exc})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
        lead = []
        for line in text.splitlines():
            if not line.startswith("#"):
                break
            lead.append(line[2:] if line.startswith("# ") else line[1:])
        return cls(data, str(path), path.resolve().parent, "\n".join(lead) or HEADER)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the scenario as TOML; a relative system path is rewritten for the new folder."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        data = copy.deepcopy(self.data)
        if self.folder is not None and is_path(data["system"]):
            target = (self.folder / data["system"]).resolve()
            data["system"] = os.path.relpath(target, path.resolve().parent)
        path.write_text(dumps(data, self.header))
        return path

    # --- values --------------------------------------------------------------------------------
    def get(self, dotted: str, default: Any = None) -> Any:
        node: Any = self.data
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return default
            node = node[part]
        return node

    def table(self, name: str) -> dict[str, Any]:
        found = self.get(name, {})
        return found if isinstance(found, dict) else {}

    def with_values(self, assignments: list[str] | dict[str, Any], source: str = "--set") -> Scenario:
        """A copy with ``KEY=VALUE`` assignments (VALUE in TOML, or a bare word as a string; an
        empty VALUE removes the key), or a {dotted key: value} dict (None removes)."""
        pairs = assignments.items() if isinstance(assignments, dict) else map(_parse, assignments)
        data = copy.deepcopy(self.data)
        for dotted, value in pairs:
            *tables, key = dotted.split(".")
            node = data
            for part in tables:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise ScenarioError(f"{source}: field {dotted!r}: {part!r} is not a table")
            if value is None:
                node.pop(key, None)
            else:
                node[key] = value
        name = self.source if self.source.endswith(f" with {source}") else f"{self.source} with {source}"
        return Scenario(data, name, self.folder, self.header)

    @property
    def controller(self) -> str:
        return self.data["controller"]

    def system_reference(self) -> str:
        """The system as ``load_model`` takes it: a name, or a path resolved from the file."""
        system = self.data["system"]
        if is_path(system) and self.folder is not None:
            return str((self.folder / system).resolve())
        return system


def is_path(system: str) -> bool:
    return system.startswith(".") or "/" in system or os.sep in system


def _parse(assignment: str) -> tuple[str, Any]:
    key, eq, text = assignment.partition("=")
    key = key.strip()
    if not eq or not key:
        raise ScenarioError(f"--set {assignment!r}: expected KEY=VALUE, e.g. adaptive.kd=[10, 10, 5]")
    text = text.strip()
    if not text:
        return key, None
    try:
        return key, tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return key, text  # a bare word: controller=robust
