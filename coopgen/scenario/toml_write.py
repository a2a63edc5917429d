"""Writing a scenario back as TOML: the few kinds of value the schema has (strings, booleans,
numbers, lists of numbers, lists of lists, tables), floats in their shortest exact form, so that
reading the text back gives the same numbers."""

from __future__ import annotations

import json
import math
from typing import Any

LINE = 100  # a list longer than this is wrapped, one entry per line


def value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"a scenario holds finite numbers only, got {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string is a JSON string
    if isinstance(v, list | tuple):
        items = [value(x) for x in v]
        flat = "[" + ", ".join(items) + "]"
        if len(flat) <= LINE:
            return flat
        return "[\n" + "".join(f"    {x},\n" for x in items) + "]"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def dumps(data: dict[str, Any], header: str = "") -> str:
    """``data`` (plain keys first, then its tables, nested ones as [a.b]) as TOML text."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += _table(data, "")
    return "\n".join(lines).strip() + "\n"


def _table(data: dict[str, Any], prefix: str) -> list[str]:
    out = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            name = f"{prefix}.{k}" if prefix else k
            out += ["", f"[{name}]"] + _table(v, name)
    return out
