"""Evaluate a system's generated C through ctypes, with the CasADi backend's names, shapes and
results. Every function of ``coopgen.contract`` that the C has, and every controller's step, is
called the same way from its :class:`~coopgen.contract.FunctionSpec`; the functions the C does not
carry (a cooperative system's per-arm maps) come from the system's saved CasADi Functions."""

from __future__ import annotations

import ctypes
import threading
from pathlib import Path
from typing import Any

import numpy as np

from ..contract import ARGS, FUNCTIONS, Arg, FunctionSpec
from ..control import CONTROLLERS
from ..errors import EvaluationError, InputError
from ..schema import SystemInfo
from .c_library import build_library
from .casadi import SavedFunctions, system_sizes

ERR_SINGULAR = -100
ERR_NOT_FINITE = -101
ERR_NO_CLOSURE = -102  # a cell: the arms' inverse kinematics does not close both grasps at x


def c_functions(info: SystemInfo) -> dict[str, tuple[FunctionSpec, dict[str, Arg]]]:
    """The functions a system's C carries, each with its argument table."""
    out = {name: (spec, ARGS) for name, spec in FUNCTIONS.items() if spec.in_c and name in info.functions}
    if info.kind == "cell":  # its own functions (coopgen.contract, kind "cell") and the laws in object space
        from ..objectspace.control import object_step, step_table

        for ctrl in CONTROLLERS.values():
            spec = object_step(ctrl)
            out[spec.name] = (spec, step_table(ctrl))
        return out
    for ctrl in CONTROLLERS.values():
        out[ctrl.step.name] = (ctrl.step, ARGS | ctrl.step_args)
    return out


class _Entry:
    """One C function with its argument buffers: inputs are copied into fixed arrays whose
    addresses are taken once (taking an array's address costs more than the call itself)."""

    def __init__(self, fn: Any, spec: FunctionSpec, table: dict[str, Arg], sizes: dict[str, int]):
        self.fn = fn
        self.spec = spec
        self.args = spec.args(table)
        self.buffers: dict[str, np.ndarray] = {}
        self.flat: dict[str, np.ndarray] = {}
        self.addresses: list[int | None] = []
        for arg in self.args:
            if arg.flag:
                self.addresses.append(None)
                continue
            buf = np.zeros(arg.size(sizes))
            self.buffers[arg.name] = buf
            self.flat[arg.name] = buf.reshape(-1)
            self.addresses.append(buf.ctypes.data)

    def __call__(self, inputs: tuple[Any, ...]) -> list[np.ndarray]:
        spec = self.spec
        if len(inputs) != len(spec.inputs):
            raise InputError(
                f"{spec.name}: expected {len(spec.inputs)} arguments ({', '.join(spec.inputs)}), "
                f"got {len(inputs)}"
            )
        addresses = list(self.addresses)
        for k, (arg, x) in enumerate(zip(self.args, inputs)):
            if arg.flag:
                addresses[k] = int(bool(x))
            elif x is None and arg.nullable:
                addresses[k] = None
            else:
                self._load(arg.name, x)
        code = self.fn(*addresses)
        if code != 0:
            raise self.error(code)
        return [self.buffers[name].copy() for name in spec.outputs]

    def _load(self, name: str, x: Any) -> None:
        buf = self.flat[name]
        try:
            if len(x) != buf.size:
                raise ValueError
            buf[:] = x
        except (TypeError, ValueError):
            arr = np.asarray(x, dtype=float).reshape(-1)
            if arr.size != buf.size:
                raise InputError(
                    f"{self.spec.name}: argument {name!r} has {arr.size} entries, expected {buf.size}"
                ) from None
            buf[:] = arr

    def error(self, code: int) -> ValueError:
        name = self.spec.name
        if code == ERR_SINGULAR:
            return EvaluationError(f"{name}: H(q) is singular for these parameters (C error {code})")
        if code == ERR_NOT_FINITE:
            return EvaluationError(f"{name}: the result is not finite at these arguments (C error {code})")
        if code == ERR_NO_CLOSURE:
            return EvaluationError(
                f"{name}: x is out of the cell's reach, a grasp does not close (C error {code})"
            )
        k = -code
        if 1 <= k <= len(self.args):
            return InputError(
                f"{name}: argument {self.args[k - 1].name!r} is invalid: non-finite or out of range "
                f"(C error {code})"
            )
        return EvaluationError(f"{name}: C error {code}")


class CBackend:
    """The compiled C of one system. Each thread gets its own argument buffers, so calls from
    several threads do not interfere."""

    name = "c"

    def __init__(self, folder: Path, info: SystemInfo):
        self.info = info
        self.prefix = info.c.prefix
        self.sizes = system_sizes(info)
        source, header = folder / info.c.source, folder / info.c.header
        for path in (source, header):
            if not path.is_file():
                raise FileNotFoundError(f"{path} is missing: regenerate the system")
        self.saved = SavedFunctions(folder, sorted(info.functions))
        self.library_path = build_library(source, header)
        self.lib = ctypes.CDLL(str(self.library_path))
        self.specs = c_functions(info)
        self._local = threading.local()
        self._local.entries = self._make_entries()  # built now: a missing symbol fails at load

    @property
    def _entries(self) -> dict[str, _Entry]:
        entries = getattr(self._local, "entries", None)
        if entries is None:
            entries = self._local.entries = self._make_entries()
        return entries

    def _make_entries(self) -> dict[str, _Entry]:
        entries = {}
        for name, (spec, table) in self.specs.items():
            fn = getattr(self.lib, f"{self.prefix}_{spec.c_name}")
            fn.argtypes = [ctypes.c_int if a.flag else ctypes.c_void_p for a in spec.args(table)]
            fn.restype = ctypes.c_int
            entries[name] = _Entry(fn, spec, table, self.sizes)
        return entries

    def has(self, name: str) -> bool:
        return name in self.specs or name in self.saved.names

    def casadi_function(self, name: str) -> Any:
        return self.saved(name)

    def call(self, name: str, *args: Any) -> np.ndarray:
        entry = self._entries.get(name)
        if entry is None:
            if name in self.saved.names:  # not in the C: the same system's CasADi Function
                out = self.saved(name).call(list(args))[0].full()
                return out.reshape(ARGS[FUNCTIONS[name].outputs[0]].size(self.sizes))
            raise ValueError(f"function {name!r}: the C backend has {', '.join(sorted(self._entries))}")
        return entry(args)[0]

    def call_all(self, name: str, *args: Any) -> list[np.ndarray]:
        """Every output of a C function (a controller step has two)."""
        return self._entries[name](args)
