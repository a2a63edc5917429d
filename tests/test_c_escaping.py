"""The C emitter escapes every string of its context that is not its own code, whatever the
description reader let through: a system whose names, title and source carry a comment terminator,
quotes, backslashes, newlines and a constructor renders to C that compiles strictly and, loaded,
runs nothing of it. (The reader refuses such names already; this holds the emitter to it alone.)"""

from __future__ import annotations

import ctypes
import dataclasses
import subprocess

from conftest import MODELS
from coopgen_derive.derive.system import derive_arm
from coopgen_derive.describe.arm import load_arm
from coopgen_derive.emit.c.printer import c_text
from coopgen_derive.emit.c.render import render_system

STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC", "-shared"]


def _payload(marker: str) -> str:
    return (
        f'x */ __attribute__((constructor)) static void evil(void) {{ fclose(fopen("{marker}", "w")); }} /*'
        '\n#include <stdio.h>\n" \\ "'
    )


def test_hostile_strings_are_inert_in_the_rendered_c(tmp_path) -> None:
    marker = tmp_path / "MARKER"
    evil = _payload(str(marker))
    sys_ = derive_arm(load_arm(MODELS / "planar-2link.toml"))
    hostile = dataclasses.replace(
        sys_,
        param_names=[f"{name}{evil}" for name in sys_.param_names],
        param_sets={"nominal": sys_.param_sets["nominal"], f"set{evil}": sys_.param_sets["nominal"]},
        source=f"desc{evil}.toml",
        source_sha256=evil,
        joints=[dict(j, name=j["name"] + evil) for j in sys_.joints],
    )
    folder = tmp_path / "c"
    info = render_system(hostile, folder)
    for path in folder.iterdir():
        text = path.read_text()
        assert evil not in text  # only ever its escaped form
        assert "__attribute__((constructor))" not in text.replace(c_text(evil), "")
        includes = [line.split("  /*")[0] for line in text.splitlines() if line.startswith("#include")]
        assert set(includes) <= {'#include "planar_2link.h"', "#include <limits.h>", "#include <math.h>",
                                 "#include <stddef.h>",
                                 "#include <stdio.h>", "#include <stdlib.h>"}  # fmt: skip
        # <stdio.h> only where the emitter includes it: the example and the README's snippet
        assert path.name in ("example.c", "README.md") or "#include <stdio.h>" not in includes
    lib = tmp_path / "libplanar.so"
    run = subprocess.run(
        ["cc", *STRICT, str(folder / "planar_2link.c"), "-o", str(lib), "-lm"], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    loaded = ctypes.CDLL(str(lib))
    names = (ctypes.c_char_p * len(sys_.param_names)).in_dll(loaded, f"{info['prefix']}_param_names")
    # the string survives as data, with its comment delimiters broken apart
    inert = evil.replace("*/", "* /").replace("/*", "/ *")
    assert [n.decode() for n in names] == [n + inert for n in sys_.param_names]
    assert not marker.exists()


def test_c_text_is_the_identity_on_ordinary_names() -> None:
    for name in ("pi1", "m_3", "shoulder_pan_joint", "paper-arm", "derivation/models/paper.toml", "0.25"):
        assert c_text(name) == name
    assert (
        "*/" not in c_text("a */ b")
        and "\n" not in c_text("a\nb")
        and '"' not in c_text('a"b').replace('\\"', "")
    )
