"""Evaluate a system's generated C (``generated/c/<system>/``) through ctypes.

The source is compiled once, with the system's C compiler, into a shared library in a cache
folder named by a hash of the sources and the compile command, so a changed source or compiler
builds anew and an unchanged one is reused across processes. Results are those of the CasADi
backend, with the same names and shapes.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

import numpy as np

CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")

# backend name -> (C function suffix, inputs, outputs); sizes: "n", "p", "nn", "np", "3", "3n"
FUNCTIONS: dict[str, tuple[str, list[tuple[str, str]], list[tuple[str, str]]]] = {
    "H": ("mass_matrix", [("q", "n"), ("pi", "p")], [("H", "nn")]),
    "C": ("coriolis_matrix", [("q", "n"), ("qd", "n"), ("pi", "p")], [("C", "nn")]),
    "G": ("gravity", [("q", "n"), ("pi", "p")], [("G", "n")]),
    "Y": ("regressor", [("q", "n"), ("qd", "n"), ("v", "n"), ("a", "n")], [("Y", "np")]),
    "inverse_dynamics": (
        "inverse_dynamics",
        [("q", "n"), ("qd", "n"), ("qdd", "n"), ("pi", "p")],
        [("tau", "n")],
    ),
    "forward_dynamics": (
        "forward_dynamics",
        [("q", "n"), ("qd", "n"), ("tau", "n"), ("pi", "p")],
        [("qdd", "n")],
    ),
    "tool_position": ("tool_position", [("q", "n")], [("p", "3")]),
    "tool_jacobian": ("tool_jacobian", [("q", "n")], [("J", "3n")]),
    "tool_jdot_qd": ("tool_jdot_qd", [("q", "n"), ("qd", "n")], [("jdot_qd", "3")]),
}

ADAPTIVE_ARGS = ("q", "qd", "q_des", "qd_des", "qdd_des", "pi_hat", "lam", "kd", "kpi", "pi_lo", "pi_hi")
ROBUST_ARGS = ("q", "qd", "q_des", "qd_des", "qdd_des", "pi0", "rho", "eps", "lam", "kd", "norm_bound")
ERR_SINGULAR = -100


class CompilerError(RuntimeError):
    """No C compiler, or the generated source did not compile."""


def cache_root() -> Path:
    """``$COOPGEN_CACHE``, else ``$XDG_CACHE_HOME/coopgen``, else ``~/.cache/coopgen``."""
    if os.environ.get("COOPGEN_CACHE"):
        return Path(os.environ["COOPGEN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "coopgen"


def find_compiler() -> str:
    """``$CC``, else ``cc`` on the PATH."""
    cc = os.environ.get("CC") or "cc"
    path = shutil.which(cc)
    if path is None:
        raise CompilerError(
            f"backend 'c' needs a C compiler: {cc!r} is not on the PATH "
            "(install one, e.g. gcc or clang, or set CC to its path); backend='casadi' needs none"
        )
    return path


def build_library(source: Path, header: Path) -> Path:
    """Compile ``source`` into ``<cache>/<hash>/lib<stem>.so`` unless it is there already."""
    cc = find_compiler()
    lib_name = f"lib{source.stem}{'.dylib' if sys.platform == 'darwin' else '.so'}"
    command = [cc, *CFLAGS, "-I", str(header.parent), "-o", "{out}", str(source), "-lm"]
    digest = hashlib.sha256()
    for part in (source.read_bytes(), header.read_bytes(), " ".join(command).encode()):
        digest.update(hashlib.sha256(part).digest())
    folder = cache_root() / digest.hexdigest()[:24]
    lib = folder / lib_name
    if lib.exists():
        return lib
    folder.mkdir(parents=True, exist_ok=True)
    # build beside the target, then rename: concurrent builders never see a half-written file
    fd, tmp = tempfile.mkstemp(prefix=f".{lib_name}.", dir=folder)
    os.close(fd)
    try:
        run = subprocess.run(
            [tmp if part == "{out}" else part for part in command], capture_output=True, text=True
        )
        if run.returncode != 0:
            raise CompilerError(f"compiling {source} failed ({' '.join(command)}):\n{run.stderr}")
        os.replace(tmp, lib)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return lib


class _Entry:
    """One C function with its argument buffers: inputs are copied into fixed arrays whose
    addresses are taken once (taking an array's address costs more than the call itself)."""

    def __init__(self, fn: Any, name: str, args: list[tuple[str, int | None]], shapes: dict[str, tuple]):
        self.fn = fn
        self.name = name
        self.names = [a for a, _ in args]
        self.buffers: dict[str, np.ndarray] = {}
        self.flat: dict[str, np.ndarray] = {}
        self.addresses: list[int | None] = []
        for arg, _ in args:
            shape = shapes.get(arg)
            if shape is None:  # an int flag
                self.addresses.append(None)
                continue
            buf = np.zeros(shape)
            self.buffers[arg] = buf
            self.flat[arg] = buf.reshape(-1)
            self.addresses.append(buf.ctypes.data)

    def load(self, arg: str, x: Any) -> None:
        buf = self.flat[arg]
        try:
            if len(x) != buf.size:
                raise ValueError
            buf[:] = x
        except (TypeError, ValueError):
            arr = np.asarray(x, dtype=float).reshape(-1)
            if arr.size != buf.size:
                raise ValueError(
                    f"{self.name}: argument {arg!r} has {arr.size} entries, expected {buf.size}"
                ) from None
            buf[:] = arr

    def error(self, code: int) -> ValueError:
        if code == ERR_SINGULAR:
            return ValueError(f"{self.name}: H(q) is singular for these parameters (C error {code})")
        k = -code
        if 1 <= k <= len(self.names):
            return ValueError(
                f"{self.name}: argument {self.names[k - 1]!r} is invalid: non-finite or out of range "
                f"(C error {code})"
            )
        return ValueError(f"{self.name}: C error {code}")


class CBackend:
    """The compiled C of one system. Each thread gets its own argument buffers, so calls from
    several threads do not interfere."""

    name = "c"

    def __init__(self, folder: Path, meta: dict[str, Any]):
        self.n = int(meta["n_joints"])
        self.p = len(meta["param_names"])
        system = meta["name"]
        self.prefix = system.replace("-", "_").lower()
        info = meta.get("c") or {}
        root = Path(folder).parent
        source = root / info.get("source", f"c/{system}/{self.prefix}.c")
        header = root / info.get("header", f"c/{system}/{self.prefix}.h")
        for path in (source, header):
            if not path.exists():
                raise FileNotFoundError(f"{path} is missing: run `make generate`")
        self.library_path = build_library(source, header)
        self.lib = ctypes.CDLL(str(self.library_path))
        self._local = threading.local()
        self._local.entries = self._make_entries()  # built now: a missing symbol fails at load

    @property
    def _entries(self) -> dict[str, _Entry]:
        entries = getattr(self._local, "entries", None)
        if entries is None:
            entries = self._local.entries = self._make_entries()
        return entries

    def _make_entries(self) -> dict[str, _Entry]:
        n, p = self.n, self.p
        shape_of = {"n": (n,), "p": (p,), "nn": (n, n), "np": (n, p), "3": (3,), "3n": (3, n)}
        # outputs in the CasADi backend's shapes: vectors as columns
        out_shape = {"n": (n, 1), "p": (p, 1), "nn": (n, n), "np": (n, p), "3": (3, 1), "3n": (3, n)}
        entries: dict[str, _Entry] = {}
        for name, (suffix, ins, outs) in FUNCTIONS.items():
            shapes = {a: shape_of[s] for a, s in ins} | {a: out_shape[s] for a, s in outs}
            entries[name] = self._entry(suffix, name, ins + outs, shapes)
        adaptive = list(zip(ADAPTIVE_ARGS, ("n",) * 5 + ("p", "n", "n", "p", "p", "p"))) + [("tau", "n")]
        adaptive.append(("pi_hat_dot", "p"))
        robust = list(zip(ROBUST_ARGS[:-1], ("n",) * 5 + ("p", "p", "p", "n", "n")))
        robust += [("norm_bound", None), ("tau", "n"), ("u", "p")]
        for name, args in (("adaptive_step", adaptive), ("robust_step", robust)):
            shapes = {a: shape_of[s] for a, s in args if s is not None}
            entries[name] = self._entry(name, name, args, shapes)
        return entries

    def _entry(self, suffix: str, name: str, args: list, shapes: dict[str, tuple]) -> _Entry:
        fn = getattr(self.lib, f"{self.prefix}_{suffix}")
        fn.argtypes = [ctypes.c_int if shapes.get(a) is None else ctypes.c_void_p for a, _ in args]
        fn.restype = ctypes.c_int
        return _Entry(fn, name, args, shapes)

    def functions(self) -> list[str]:
        return sorted(FUNCTIONS)

    def call(self, name: str, *args: Any) -> np.ndarray:
        """Same names, inputs and output shapes as the CasADi backend."""
        entry = self._entries.get(name)
        if entry is None or name not in FUNCTIONS:
            raise ValueError(f"function {name!r}: the C backend has {', '.join(self.functions())}")
        ins = FUNCTIONS[name][1]
        if len(args) != len(ins):
            raise ValueError(
                f"{name}: expected {len(ins)} arguments ({', '.join(a for a, _ in ins)}), got {len(args)}"
            )
        for (arg, _), x in zip(ins, args):
            entry.load(arg, x)
        code = entry.fn(*entry.addresses)
        if code != 0:
            raise entry.error(code)
        return entry.buffers[FUNCTIONS[name][2][0][0]].copy()

    def adaptive_step(
        self,
        q: Any,
        qd: Any,
        q_des: Any,
        qd_des: Any,
        qdd_des: Any,
        pi_hat: Any,
        lam: Any,
        kd: Any,
        kpi: Any,
        pi_lo: Any = None,
        pi_hi: Any = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``<p>_adaptive_step``: (tau, pi_hat_dot); the projection box needs both corners or none."""
        entry = self._entries["adaptive_step"]
        values = (q, qd, q_des, qd_des, qdd_des, pi_hat, lam, kd, kpi, pi_lo, pi_hi)
        addresses = list(entry.addresses)
        for k, (arg, x) in enumerate(zip(ADAPTIVE_ARGS, values)):
            if x is None and arg in ("pi_lo", "pi_hi"):
                addresses[k] = None
            else:
                entry.load(arg, x)
        code = entry.fn(*addresses)
        if code != 0:
            raise entry.error(code)
        return entry.buffers["tau"].copy(), entry.buffers["pi_hat_dot"].copy()

    def robust_step(
        self,
        q: Any,
        qd: Any,
        q_des: Any,
        qd_des: Any,
        qdd_des: Any,
        pi0: Any,
        rho: Any,
        eps: Any,
        lam: Any,
        kd: Any,
        norm_bound: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``<p>_robust_step``: (tau, u)."""
        entry = self._entries["robust_step"]
        values = (q, qd, q_des, qd_des, qdd_des, pi0, rho, eps, lam, kd)
        for arg, x in zip(ROBUST_ARGS, values):
            entry.load(arg, x)
        addresses = list(entry.addresses)
        addresses[10] = int(bool(norm_bound))
        code = entry.fn(*addresses)
        if code != 0:
            raise entry.error(code)
        return entry.buffers["tau"].copy(), entry.buffers["u"].copy()
