"""Evaluate the saved CasADi ``Function`` objects of one generated system.

Calls go through CasADi's buffer interface (``Function.buffer``: the Function reads and writes
numpy memory that is set up once), which costs a few microseconds where ``Function.call`` with
numpy arguments costs about a hundred; a stack of N inputs is one call of the Function's ``map``.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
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


class Buffered:
    """One Function evaluated through CasADi's buffer interface into arrays set up once. Inputs
    and outputs in CasADi's column-major order; not for sharing between threads."""

    def __init__(self, f: ca.Function):
        self.buffer, self.run = f.buffer()
        self.inputs = [np.zeros(f.numel_in(i)) for i in range(f.n_in())]
        # column-major (rows, cols) is C-order (cols, rows): the transpose is the Function's output
        self.outputs = [np.zeros((f.size2_out(i), f.size1_out(i))) for i in range(f.n_out())]
        for i, a in enumerate(self.inputs):
            self.buffer.set_arg(i, memoryview(a))
        for i, a in enumerate(self.outputs):
            self.buffer.set_res(i, memoryview(a))

    def __call__(self, args: Any) -> list[np.ndarray] | None:
        """Every output, or None when an argument does not fit."""
        for a, x in zip(self.inputs, args):
            try:
                a[:] = x
            except (TypeError, ValueError):
                flat = np.asarray(x, dtype=float).reshape(-1)
                if flat.size != a.size:
                    return None
                a[:] = flat
        self.run()
        return [o.T.copy() for o in self.outputs]


def dense(f: ca.Function) -> bool:
    """Whether every input and output of ``f`` is dense (a buffer holds nonzeros only)."""
    return all(f.nnz_in(i) == f.numel_in(i) for i in range(f.n_in())) and all(
        f.nnz_out(i) == f.numel_out(i) for i in range(f.n_out())
    )


def densified(f: ca.Function) -> ca.Function:
    """``f`` with dense outputs (the same values, structural zeros written out)."""
    if dense(f):
        return f
    x = f.sx_in() if f.is_a("SXFunction") else f.mx_in()
    return ca.Function(f.name(), x, [ca.densify(y) for y in f.call(x)], f.name_in(), f.name_out())


def evaluate_columns(f: ca.Function, args: list[np.ndarray]) -> list[np.ndarray]:
    """``f`` through its buffer: each argument holds an input's entries column by column (a
    C-order (cols, rows) array); each output is returned the same way, as (cols, rows)."""
    if not dense(f):
        raise ValueError(f"{f.name()}: a buffer needs dense inputs and outputs (see densified)")
    buffer, run = f.buffer()
    keep = [np.ascontiguousarray(a, dtype=float) for a in args]
    outs = [np.empty((f.size2_out(i), f.size1_out(i))) for i in range(f.n_out())]
    for i, a in enumerate(keep):
        if a.size != f.numel_in(i):
            raise ValueError(f"{f.name()}: input {i} has {a.size} entries, expected {f.numel_in(i)}")
        buffer.set_arg(i, memoryview(a))
    for i, a in enumerate(outs):
        buffer.set_res(i, memoryview(a))
    run()
    return outs


_MAPS: OrderedDict[tuple[int, int], tuple[ca.Function, ca.Function]] = OrderedDict()
MAPS_KEPT = 32  # building a map costs about 0.5 us per row: the last few are kept
_MAPS_LOCK = threading.Lock()


def mapped(f: ca.Function, rows: int) -> ca.Function:
    """``f.map(rows)``, remembered for the last few (function, rows)."""
    key = (id(f), rows)
    with _MAPS_LOCK:
        hit = _MAPS.get(key)
        if hit is not None and hit[0] is f:
            _MAPS.move_to_end(key)
            return hit[1]
    g = densified(f).map(rows)
    with _MAPS_LOCK:
        _MAPS[key] = (f, g)  # f kept alive, so its id is not reused while the entry lives
        while len(_MAPS) > MAPS_KEPT:
            _MAPS.popitem(last=False)
    return g


def stacked_call(f: ca.Function, rows: int, args: list[np.ndarray], stacked: list[bool]) -> list[np.ndarray]:
    """``f`` at ``rows`` rows in one evaluation of its map: each argument is (rows, k) when
    ``stacked``, else one value shared by every row; returns each output as (rows, *shape)."""
    cols = [a if s else np.broadcast_to(np.ravel(a), (rows, np.size(a))) for a, s in zip(args, stacked)]
    outs = evaluate_columns(mapped(f, rows), cols)
    return [
        np.ascontiguousarray(o.reshape(rows, f.size2_out(i), f.size1_out(i)).transpose(0, 2, 1))
        for i, o in enumerate(outs)
    ]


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
        self._local = threading.local()

    def _buffered(self, name: str) -> Buffered | None:
        cache = self._local.__dict__.setdefault("buffered", {})
        if name not in cache:
            f = densified(self.saved(name))
            cache[name] = Buffered(f) if dense(f) else None
        return cache[name]

    def fast_functions(self, defaults: dict[str, np.ndarray]) -> dict[str, Any]:
        """None: every call goes through :meth:`call` (the C backend has callables here)."""
        return {}

    def has(self, name: str) -> bool:
        return name in self.saved.names

    def casadi_function(self, name: str) -> ca.Function:
        return self.saved(name)

    def call(self, name: str, *args: Any) -> np.ndarray:
        out = self.call_all(name, *args)[0]
        shape = self.shapes.get(name)
        return out.reshape(shape) if shape is not None else out

    def call_all(self, name: str, *args: Any) -> list[np.ndarray]:
        buffered = self._buffered(name)
        outs = buffered(args) if buffered is not None else None
        if outs is None:
            outs = [o.full() for o in self.saved(name).call(list(args))]
        spec = FUNCTIONS.get(name)
        if spec is None:
            return outs
        return [np.asarray(o).reshape(ARGS[a].size(self.sizes)) for o, a in zip(outs, spec.outputs)]

    def call_stacked(self, name: str, rows: int, args: list[np.ndarray], stacked: list[bool]) -> np.ndarray:
        """Function ``name`` at ``rows`` rows at once: (rows, *its output's shape)."""
        out = stacked_call(self.saved(name), rows, args, stacked)[0]
        shape = self.shapes.get(name)
        return out.reshape((rows, *shape)) if shape is not None else out
