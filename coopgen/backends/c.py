"""Evaluate a system's generated C through ctypes, with the CasADi backend's names, shapes and
results. Every function of ``coopgen.contract`` that the C has, every controller's step and every
controller's whole-run simulator is called the same way from its
:class:`~coopgen.contract.FunctionSpec`; the functions the C does not carry (a cooperative system's
per-arm maps) come from the system's saved CasADi Functions."""

from __future__ import annotations

import ctypes
import threading
from pathlib import Path
from typing import Any

import numpy as np

from ..batch import row_of
from ..contract import ARGS, FUNCTIONS, RUN_DIMS, Arg, FunctionSpec, run_sizes
from ..control import CONTROLLERS
from ..errors import (
    CELL_NO_CLOSURE,
    NO_CLOSURE,
    NOT_FINITE,
    NOT_POSITIVE_DEFINITE,
    EvaluationError,
    InputError,
)
from ..schema import SystemInfo
from .c_extension import build_extension
from .c_library import CompilerError, build_library, cache_root
from .casadi import SavedFunctions, stacked_call, system_sizes

# The C API's codes besides -k (argument k invalid), <PREFIX>_ERR_* in every generated header.
ERR_SINGULAR = -100  # forward dynamics: H(q) is not positive definite for pi
ERR_NOT_FINITE = -101  # the inputs are finite, a result is not
ERR_NO_CLOSURE = -102  # q is outside the closed chain's workspace
ERR_DIVERGED = -103  # a whole run: some |e_i| exceeded the error bound
C_ERRORS = {ERR_SINGULAR: NOT_POSITIVE_DEFINITE, ERR_NOT_FINITE: NOT_FINITE, ERR_NO_CLOSURE: NO_CLOSURE}
__all__ = ["C_ERRORS", "CBackend", "c_functions", "cache_root"]


def c_functions(info: SystemInfo) -> dict[str, tuple[FunctionSpec, dict[str, Arg]]]:
    """The functions a system's C carries, each with its argument table."""
    out = {name: (spec, ARGS) for name, spec in FUNCTIONS.items() if spec.in_c and name in info.functions}
    if info.kind == "cell":  # its own functions (coopgen.contract, kind "cell") and the laws in object space
        from ..objectspace.control import object_simulation, object_step, step_table

        for ctrl in CONTROLLERS.values():
            spec = object_step(ctrl)
            out[spec.name] = (spec, step_table(ctrl))
            run, table = object_simulation(ctrl)
            out[run.name] = (run, table)
        return out
    for ctrl in CONTROLLERS.values():
        out[ctrl.step.name] = (ctrl.step, ARGS | ctrl.step_args)
        out[ctrl.simulation.name] = (ctrl.simulation, ctrl.simulation_args)
    return out


def is_run(spec: FunctionSpec, table: dict[str, Arg]) -> bool:
    """Whether a function's arrays are sized by its int arguments (a whole-run simulator)."""
    return any(d in RUN_DIMS for a in spec.args(table) for d in a.shape)


def argument_error(spec: FunctionSpec, args: list[Arg], code: int) -> ValueError:
    """The error of a C function's return code."""
    name = spec.name
    if code == ERR_NO_CLOSURE and "cell" in spec.kinds:  # a cell's coordinates are x, not q
        return EvaluationError(f"{name}: {CELL_NO_CLOSURE} (C error {code})", CELL_NO_CLOSURE)
    if code in C_ERRORS:
        return EvaluationError(f"{name}: {C_ERRORS[code]} (C error {code})", C_ERRORS[code])
    k = -code
    if 1 <= k <= len(args):
        return InputError(
            f"{name}: argument {args[k - 1].name!r} is invalid: non-finite or out of range (C error {code})"
        )
    return EvaluationError(f"{name}: C error {code}")


def c_argtype(arg: Arg, output: bool) -> Any:
    if arg.flag or (arg.integer and not output):
        return ctypes.c_int
    return ctypes.c_double if arg.scalar else ctypes.c_void_p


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
        return argument_error(self.spec, self.args, code)


class _RunEntry:
    """A whole-run simulator: its arrays are sized by its int arguments, so the caller's arrays
    are passed as they are (one call per run: no buffers to prepare) and the outputs allocated."""

    def __init__(
        self, fn: Any, spec: FunctionSpec, table: dict[str, Arg], sizes: dict[str, int], address: Any
    ):
        self.fn, self.spec, self.sizes = fn, spec, sizes
        self.args = spec.args(table)
        self.address = address  # function name -> its C address

    def __call__(self, inputs: tuple[Any, ...]) -> tuple[int, list[Any]]:
        spec = self.spec
        given = dict(zip(spec.inputs, inputs))
        steps, decimation = int(given["steps"]), int(given["decimation"])
        counted = steps >= 1 and decimation >= 1  # else the C refuses them before reading an array
        sizes = self.sizes | run_sizes(max(steps, 1), max(decimation, 1))
        values: list[Any] = []
        keep = []
        for arg, x in zip(self.args, inputs):
            if arg.flag or arg.integer:
                values.append(int(x))
            elif arg.scalar:
                values.append(float(x))
            elif arg.function is not None:
                values.append(None if x is None else self.address(x))
            elif x is None and arg.nullable:
                values.append(None)
            else:
                a = np.ascontiguousarray(x, dtype=float)
                if counted and a.size != int(np.prod(arg.size(sizes))):
                    raise InputError(
                        f"{spec.name}: argument {arg.name!r} has {a.size} entries, expected shape "
                        f"{arg.size(sizes)}"
                    )
                keep.append(a)
                values.append(a.ctypes.data)
        outputs = []
        for arg in self.args[len(inputs) :]:
            out = np.zeros(arg.size(sizes) or (1,), dtype=np.intc if arg.integer else float)
            outputs.append(out)
            values.append(out.ctypes.data)
        code = self.fn(*values)
        if -len(self.args) <= code < 0:
            raise argument_error(spec, self.args, code)
        return code, [int(o[0]) if o.dtype == np.intc else o for o in outputs]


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
        self.fast_error = ""
        self.extension = None
        plain = [(spec, table) for name, (spec, table) in self.specs.items() if name in FUNCTIONS]
        try:
            self.extension = build_extension(self.prefix, source, self.library_path, plain, self.sizes)
        except CompilerError as exc:  # no Python headers: every call goes through ctypes
            self.fast_error = str(exc)

    def fast_functions(self, defaults: dict[str, np.ndarray]) -> dict[str, Any]:
        """The extension's callables (``coopgen.backends.c_extension``): arrays in, a new array out
        (stacked inputs: stacked results), or None where they cannot answer; ``defaults[arg]`` is
        used where an input is None. Empty without the extension."""
        if self.extension is None:
            return {}
        out = {}
        for name in self.extension.names():
            spec = FUNCTIONS[name]
            out[name] = self.extension.kernel(name, tuple(defaults.get(a) for a in spec.inputs))
        return out

    @property
    def _entries(self) -> dict[str, _Entry]:
        entries = getattr(self._local, "entries", None)
        if entries is None:
            entries = self._local.entries = self._make_entries()
        return entries

    def _make_entries(self) -> dict[str, Any]:
        entries: dict[str, Any] = {}
        for name, (spec, table) in self.specs.items():
            fn = getattr(self.lib, f"{self.prefix}_{spec.c_name}")
            fn.argtypes = [c_argtype(a, a.name in spec.outputs) for a in spec.args(table)]
            fn.restype = ctypes.c_int
            if is_run(spec, table):
                entries[name] = _RunEntry(fn, spec, table, self.sizes, self.address)
            else:
                entries[name] = _Entry(fn, spec, table, self.sizes)
        return entries

    def address(self, name: str) -> int:
        """The C address of contract function ``name`` (for an argument that takes a function)."""
        if name not in self.specs:
            raise InputError(
                f"function {name!r}: the C of {self.info.name!r} has {', '.join(sorted(self.specs))}"
            )
        fn = getattr(self.lib, f"{self.prefix}_{FUNCTIONS[name].c_name}")
        return ctypes.cast(fn, ctypes.c_void_p).value

    def run(self, name: str, *args: Any) -> tuple[int, list[Any]]:
        """A whole-run simulator: (its return code, its outputs). An invalid argument raises; the
        other codes say why a run stopped (``ERR_DIVERGED``, ``ERR_NOT_FINITE``, ...)."""
        return self._entries[name](args)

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

    def call_stacked(self, name: str, rows: int, args: list[np.ndarray], stacked: list[bool]) -> np.ndarray:
        """Function ``name`` at ``rows`` rows, (rows, *shape): one call per row (the extension's
        callables do this in C). A failing row raises its call's own error; ``Model`` names the row
        (``coopgen.batch.raise_first_failing_row``), in the same words as on the CasADi backend."""
        if name not in self._entries:
            return self.saved_stacked(name, rows, args, stacked)
        if self.extension is not None and name in FUNCTIONS:
            kernel = self.extension.kernel(name, (None,) * len(args))
            out = kernel(*[a if s else np.ravel(a) for a, s in zip(args, stacked)])
            if out is not None:
                return out
        return np.array([self.call(name, *row_of(args, stacked, k)) for k in range(rows)])

    def saved_stacked(self, name: str, rows: int, args: list[np.ndarray], stacked: list[bool]) -> np.ndarray:
        out = stacked_call(self.saved(name), rows, args, stacked)[0]
        return out.reshape((rows, *ARGS[FUNCTIONS[name].outputs[0]].size(self.sizes)))

    def call_all(self, name: str, *args: Any) -> list[np.ndarray]:
        """Every output of a C function (a controller step has two)."""
        entry = self._entries[name]
        if isinstance(entry, _RunEntry):
            code, outputs = entry(args)
            if code != 0:
                raise argument_error(entry.spec, entry.args, code)
            return outputs
        return entry(args)
