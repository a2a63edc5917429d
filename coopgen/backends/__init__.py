"""Evaluators of the generated functions, one per backend, with one protocol: every backend
answers :meth:`Backend.call` for the functions of ``coopgen.contract`` (and the controller steps
of ``coopgen.control``) with the same names, shapes and results, and gives the CasADi Function of
any of them for composing larger graphs. :class:`coopgen.model.Model` validates inputs before
calling; nothing outside this package opens generated files."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class Backend(Protocol):
    name: str

    def call(self, name: str, *args: Any) -> np.ndarray:
        """The first output of function ``name`` at ``args`` (validated arrays, in contract order),
        in the contract's shape."""
        ...

    def call_all(self, name: str, *args: Any) -> list[np.ndarray]:
        """Every output of function ``name`` (a controller step has two)."""
        ...

    def casadi_function(self, name: str) -> Any:
        """The saved ``casadi.Function`` of ``name`` (for composing graphs; any backend has it)."""
        ...

    def call_stacked(self, name: str, rows: int, args: list[np.ndarray], stacked: list[bool]) -> np.ndarray:
        """Function ``name`` at ``rows`` rows at once, (rows, *shape): each argument a stack
        (rows, k) where ``stacked``, else one value shared by every row."""
        ...

    def fast_functions(self, defaults: dict[str, np.ndarray]) -> dict[str, Any]:
        """Callables that answer a call by themselves (arrays in, an array out) or return None
        when they cannot (the caller's checked path then says why); ``defaults[arg]`` where an
        input is None. May be empty."""
        ...

    def has(self, name: str) -> bool:
        """Whether the system has function ``name``."""
        ...
