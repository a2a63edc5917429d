"""A Python extension over a system's generated C: each function of the contract becomes a callable
that reads numpy arrays and writes new ones in C (``extension.c``), so that a call from Python costs
about what the C does plus a microsecond, and a stack of N inputs is N calls of one C loop.

Why an extension and not ctypes alone: through ctypes each call pays for converting and copying
every argument in Python (a few microseconds, more than the arithmetic); Pinocchio's calls cost
about one. The extension is built from the system's own source, this package's ``extension.c`` and
a table of adapters written here from the contract, compiled once into the C backend's cache. It
needs the Python headers; without them the backend keeps to ctypes (``CBackend.fast_error`` says
why).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import math
import os
import sys
import sysconfig
from pathlib import Path
from types import ModuleType

import numpy as np

from ..contract import Arg, FunctionSpec
from .c_library import CFLAGS, CompilerError, compile_once, digest_of, find_compiler, private_folder

HERE = Path(__file__).resolve().parent
GLUE = ("extension.h", "extension.c")


def extension_source(prefix: str, source: Path, specs: list[tuple[FunctionSpec, dict[str, Arg]]],
                     sizes: dict[str, int], module: str) -> str:  # fmt: skip
    """The module's C: the system's source, one adapter per function and the table of them."""
    lines = [f"#define MODULE_NAME {module}", f'#include "{source.name}"', '#include "extension.h"', ""]
    entries = []
    for spec, table in specs:
        ins = [f"in[{i}]" for i in range(len(spec.inputs))]
        outs = [f"out[{i}]" for i in range(len(spec.outputs))]
        lines += [
            f"static int call_{spec.c_name}(const double *const *in, double *const *out)",
            "{",
            f"    return {prefix}_{spec.c_name}({', '.join(ins + outs)});",
            "}",
            "",
        ]
        in_len = [str(math.prod(table[a].size(sizes))) for a in spec.inputs]
        shapes = [table[a].size(sizes) for a in spec.outputs]
        dims = ", ".join(str(len(s)) for s in shapes)
        out_shape = ", ".join("{" + ", ".join(str(d) for d in (*s, 1)[:2]) + "}" for s in shapes)
        entries.append(
            f'    {{"{spec.name}", call_{spec.c_name}, {len(ins)}, {len(outs)}, {{{", ".join(in_len)}}}, '
            f"{{{dims}}}, {{{out_shape}}}}},"
        )
    lines += ["static const struct entry ENTRIES[] = {", *entries, "};"]
    lines += [f"#define N_ENTRIES {len(entries)}", '#include "extension.c"', ""]
    return "\n".join(lines)


def build_extension(
    prefix: str, source: Path, library: Path, specs: list[tuple[FunctionSpec, dict[str, Arg]]],
    sizes: dict[str, int],
) -> ModuleType:  # fmt: skip
    """Compile (once, beside the system's library in the cache) and load the extension."""
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise CompilerError(f"the fast path needs the Python headers (Python.h, not in {include})")
    glue = b"".join((HERE / name).read_bytes() for name in GLUE)
    key = digest_of(glue, repr([(s.name, s.inputs, s.outputs) for s, _ in specs]).encode(),
                    sys.version.encode(), np.__version__.encode())  # fmt: skip
    module = f"_coopgen_{prefix}_{key}"
    folder = library.parent / f"python-{key}"
    text = extension_source(prefix, source, specs, sizes, module)
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    target = folder / f"{module}{suffix}"
    if not target.exists():
        private_folder(folder)
        tmp = folder / f".{module}.c.{os.getpid()}"
        tmp.write_text(text)
        os.replace(tmp, folder / f"{module}.c")
    flags = [f for f in CFLAGS if f != "-std=c99"]  # Python's headers need more than C99
    command = [find_compiler(), *flags, "-I", str(source.parent), "-I", str(HERE), "-I", str(include)]
    command += ["-I", np.get_include(), "-o", "{out}", str(folder / f"{module}.c"), "-lm"]
    if sys.platform == "darwin":
        command += ["-undefined", "dynamic_lookup"]
    compile_once(target, command, f"the Python extension of {source}")
    loader = importlib.machinery.ExtensionFileLoader(module, str(target))
    spec = importlib.util.spec_from_loader(module, loader)
    if spec is None:
        raise CompilerError(f"cannot load {target}")
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod
