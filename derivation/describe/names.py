"""The names a description gives: one pattern for all of them, checked when the file is read.

Names end up as sympy symbols, dictionary keys of generated metadata, strings and comments in
generated C, and (system names) folder names on disk. So they are identifiers:

* ``NAME = [A-Za-z][A-Za-z0-9_]{0,63}``: quantities, parameters, parameter sets, links and arms;
* ``SYSTEM_NAME = [a-z][a-z0-9_-]{0,63}``: the same with ``-`` allowed after the first character
  (``paper-arm``) and lower case only, because the name is a folder of ``generated/`` (on a
  case-insensitive disk ``Paper`` and ``paper`` would be one folder) and gives the C prefix
  (``paper_arm``), which is lower case anyway.

Neither admits ``/``, ``.``, whitespace, quotes, ``*``, a newline or a leading ``_``, so no name can
leave its folder, close a C comment or string, or name a Python dunder. Quantity names are also
symbols of the expressions and must not be one of ``RESERVED``: the expression grammar's own words
and the symbols the derivation itself introduces (a quantity named ``q1`` would be the joint angle).
"""

from __future__ import annotations

import keyword
import re

from .expressions import CONSTANTS, FUNCTIONS

MAX_NAME = 64
NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")
SYSTEM_NAME = re.compile(r"[a-z][a-z0-9_-]{0,63}")

# Symbols of the derivation: joint angles q1.., rates qd1.., v1.., a1.., parameters pi_1.. and the
# standard inertial parameters m_1, mx_1, .., Izz_1 of each link.
DERIVATION_SYMBOLS = re.compile(r"(q|qd|v|a)[0-9]+|(pi|m|mx|my|mz|Ixx|Ixy|Iyy|Ixz|Iyz|Izz)_[0-9]+")
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS) | frozenset(keyword.kwlist)


def name_problem(value: object, system: bool = False) -> str | None:
    """Why ``value`` is not a valid name (None if it is)."""
    pattern = SYSTEM_NAME if system else NAME
    if not isinstance(value, str):
        return f"expected a name (a string matching {pattern.pattern})"
    if not pattern.fullmatch(value):
        return f"not a valid name: names match {pattern.pattern}"
    return None


def quantity_problem(value: object) -> str | None:
    """Why ``value`` cannot name a quantity (None if it can)."""
    why = name_problem(value)
    if why is not None:
        return why
    assert isinstance(value, str)
    if value in RESERVED:
        return "the name is reserved (a function, constant or keyword of the expressions)"
    if DERIVATION_SYMBOLS.fullmatch(value):
        return "the name is reserved: the derivation uses it (joint angles q1.., rates, pi_1.., m_1..)"
    return None


def as_identifier(text: str, system: bool = False) -> str | None:
    """``text`` made a valid name (for names that come from a file of another format, such as a
    URDF's ``shoulder-link`` or ``UR5e``): other characters become ``_``, a system name is lower
    case, a name that does not start with a letter gets a prefix. None when nothing is left."""
    body = re.sub(r"[^A-Za-z0-9_-]" if system else r"[^A-Za-z0-9_]", "_", text.strip())
    body = body.lower() if system else body
    if not body.strip("_-"):
        return None
    if not body[0].isalpha():
        body = ("r_" if system else "l_") + body
    body = body[:MAX_NAME]
    return body if (SYSTEM_NAME if system else NAME).fullmatch(body) else None
