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

_double_p = ctypes.POINTER(ctypes.c_double)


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


class CBackend:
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
        self._sizes = {"n": self.n, "p": self.p, "nn": self.n * self.n, "np": self.n * self.p, "3": 3}
        self._sizes["3n"] = 3 * self.n
        self._shapes = {
            "n": (self.n, 1),
            "p": (self.p, 1),
            "nn": (self.n, self.n),
            "np": (self.n, self.p),
            "3": (3, 1),
            "3n": (3, self.n),
        }
        self._functions = {}
        for name, (suffix, ins, outs) in FUNCTIONS.items():
            f = getattr(self.lib, f"{self.prefix}_{suffix}")
            f.argtypes = [ctypes.c_void_p] * (len(ins) + len(outs))
            f.restype = ctypes.c_int
            self._functions[name] = (f, ins, outs)
        self._adaptive = getattr(self.lib, f"{self.prefix}_adaptive_step")
        self._adaptive.argtypes = [ctypes.c_void_p] * 13
        self._adaptive.restype = ctypes.c_int
        self._robust = getattr(self.lib, f"{self.prefix}_robust_step")
        self._robust.argtypes = [ctypes.c_void_p] * 10 + [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
        self._robust.restype = ctypes.c_int

    def functions(self) -> list[str]:
        return sorted(self._functions)

    def _vector(self, x: Any, size: str, fn: str, arg: str) -> np.ndarray:
        arr = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
        if arr.size != self._sizes[size]:
            raise ValueError(f"{fn}: argument {arg!r} has {arr.size} entries, expected {self._sizes[size]}")
        return arr

    def call(self, name: str, *args: np.ndarray) -> np.ndarray:
        """Same names, inputs and output shapes as the CasADi backend."""
        try:
            f, ins, outs = self._functions[name]
        except KeyError:
            raise ValueError(f"function {name!r}: the C backend has {', '.join(self.functions())}") from None
        if len(args) != len(ins):
            raise ValueError(f"{name}: expected {len(ins)} arguments ({', '.join(a for a, _ in ins)}), got {len(args)}")
        arrays = [self._vector(x, size, name, arg) for x, (arg, size) in zip(args, ins)]
        out = np.empty(self._shapes[outs[0][1]], dtype=np.float64)
        code = f(*[a.ctypes.data for a in arrays], out.ctypes.data)
        if code != 0:
            raise self._error(name, [a for a, _ in ins + outs], code)
        return out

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
        """``<p>_adaptive_step``: (tau, pi_hat_dot)."""
        sizes = ("n", "n", "n", "n", "n", "p", "n", "n", "p", "p", "p")
        values = (q, qd, q_des, qd_des, qdd_des, pi_hat, lam, kd, kpi, pi_lo, pi_hi)
        arrays = [
            None if (x is None and arg in ("pi_lo", "pi_hi")) else self._vector(x, s, "adaptive_step", arg)
            for x, s, arg in zip(values, sizes, ADAPTIVE_ARGS)
        ]
        tau = np.empty(self.n)
        rate = np.empty(self.p)
        ptrs = [None if a is None else a.ctypes.data for a in arrays]
        code = self._adaptive(*ptrs, tau.ctypes.data, rate.ctypes.data)
        if code != 0:
            raise self._error("adaptive_step", [*ADAPTIVE_ARGS, "tau", "pi_hat_dot"], code)
        return tau, rate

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
        sizes = ("n", "n", "n", "n", "n", "p", "p", "p", "n", "n")
        values = (q, qd, q_des, qd_des, qdd_des, pi0, rho, eps, lam, kd)
        arrays = [self._vector(x, s, "robust_step", arg) for x, s, arg in zip(values, sizes, ROBUST_ARGS)]
        tau = np.empty(self.n)
        u = np.empty(self.p)
        code = self._robust(*[a.ctypes.data for a in arrays], int(bool(norm_bound)), tau.ctypes.data, u.ctypes.data)
        if code != 0:
            raise self._error("robust_step", [*ROBUST_ARGS, "tau", "u"], code)
        return tau, u

    def _error(self, fn: str, names: list[str], code: int) -> ValueError:
        if code == ERR_SINGULAR:
            return ValueError(f"{fn}: H(q) is singular for these parameters (C error {code})")
        k = -code
        if 1 <= k <= len(names):
            return ValueError(f"{fn}: argument {names[k - 1]!r} is invalid: non-finite or out of range (C error {code})")
        return ValueError(f"{fn}: C error {code}")
