"""Evaluate the saved CasADi ``Function`` objects of one generated system."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..contract import ARGS, FUNCTIONS
from ..schema import SystemInfo


def system_sizes(info: SystemInfo) -> dict[str, int]:
    """The contract's dimensions for one system: n, p and m (the joints of all its arms), and a
    cell's nx and nw."""
    return info.sizes


class SavedFunctions:
    """The ``<name>.casadi`` files of a system folder, loaded on first use."""

    def __init__(self, folder: Path, names: list[str]):
        self.folder = folder
        self.names = set(names)
        self.loaded: dict[str, ca.Function] = {}

    def __call__(self, name: str) -> ca.Function:
        f = self.loaded.get(name)
        if f is None:
            if name not in self.names:
                raise ValueError(f"function {name!r}: this system has {', '.join(sorted(self.names))}")
            path = self.folder / f"{name}.casadi"
            if not path.is_file():
                raise FileNotFoundError(f"{path} is missing: regenerate the system")
            f = self.loaded[name] = ca.Function.load(str(path))
        return f


class CasadiBackend:
    name = "casadi"

    def __init__(self, folder: Path, info: SystemInfo):
        self.saved = SavedFunctions(folder, sorted(info.functions))
        self.sizes = sizes = system_sizes(info)
        self.shapes = {
            name: ARGS[spec.outputs[0]].size(sizes)
            for name, spec in FUNCTIONS.items()
            if name in info.functions
        }
        for name in info.functions:  # fail at load, not at the first call
            self.saved(name)

    def has(self, name: str) -> bool:
        return name in self.saved.names

    def casadi_function(self, name: str) -> ca.Function:
        return self.saved(name)

    def call(self, name: str, *args: Any) -> np.ndarray:
        # Passing the arrays straight through avoids a DM copy per argument (about half the cost).
        out = self.saved(name).call(list(args))[0].full()
        shape = self.shapes.get(name)
        return out.reshape(shape) if shape is not None else out

    def call_all(self, name: str, *args: Any) -> list[np.ndarray]:
        outs = [o.full() for o in self.saved(name).call(list(args))]
        spec = FUNCTIONS.get(name)
        if spec is None:
            return outs
        return [o.reshape(ARGS[a].size(self.sizes)) for o, a in zip(outs, spec.outputs)]
