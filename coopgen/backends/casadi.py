"""Evaluate the saved CasADi ``Function`` objects of one generated system."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np


class CasadiBackend:
    name = "casadi"

    def __init__(self, folder: Path, function_names: list[str]):
        self.functions: dict[str, ca.Function] = {}
        for fname in function_names:
            path = folder / f"{fname}.casadi"
            if not path.exists():
                raise FileNotFoundError(f"{path} is missing: run `make generate`")
            self.functions[fname] = ca.Function.load(str(path))

    def function(self, name: str) -> ca.Function:
        """The CasADi Function itself, for composing into larger graphs."""
        return self.functions[name]

    def call(self, name: str, *args: np.ndarray) -> np.ndarray:
        # Passing the arrays straight through avoids a DM copy per argument (about half the cost).
        return self.functions[name].call(list(args))[0].full()
