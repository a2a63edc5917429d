"""Checking the arguments of a contract function called with one value or with stacks of them.

An input of length k is one value when it has shape (k,) (or the column (k, 1)), and a stack of N
values when it has shape (N, k); a call with any stack runs once per row (values that are not
stacked are shared by every row) and returns the results stacked, (N, ...)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .arrays import Array, as_vector, real_array
from .errors import EvaluationError, InputError


def as_input(x: Any, k: int, name: str) -> tuple[Array, bool]:
    """``x`` as one checked vector of length ``k`` (False) or a checked stack (N, k) (True)."""
    arr = real_array(x, name, f"{k} numbers")
    if arr.ndim == 2 and arr.shape[1] != k and arr.shape != (k, 1):
        raise InputError(f"{name}: expected shape ({k},) or a stack (N, {k}), got {arr.shape}")
    if arr.ndim != 2 or arr.shape[1] != k or arr.shape == (k, 1) and k != 1:
        return as_vector(arr, k, name), False
    finite = np.isfinite(arr).all(axis=1)
    if not finite.all():
        row = int(np.argmin(finite))
        raise InputError(f"{name}: row {row} of the stack contains a non-finite value: {arr[row].tolist()}")
    return arr, True


def stack_rows(names: tuple[str, ...], values: list[Array], stacked: list[bool]) -> int | None:
    """The number of rows of the stacked inputs (None: no stack); stacks must agree."""
    counts = {name: len(v) for name, v, s in zip(names, values, stacked) if s}
    if not counts:
        return None
    if len(set(counts.values())) > 1:
        shown = ", ".join(f"{name} has {n}" for name, n in counts.items())
        raise InputError(f"{', '.join(counts)}: stacks of different lengths ({shown} rows)")
    return next(iter(counts.values()))


def row_of(values: list[Array], stacked: list[bool], k: int) -> list[Array]:
    """The arguments of row ``k``."""
    return [v[k] if s else v for v, s in zip(values, stacked)]


def raise_first_failing_row(
    single_call: Callable[[tuple[Array, ...]], object], values: list[Array], stacked: list[bool], rows: int
) -> None:
    """Raise the error of the first row whose single call ``single_call(row's arguments)`` fails,
    as "row k: " and then exactly that call's message (and reason); return if every row passes.

    A stacked call's own failure does not say why a row fails (CasADi's map shows an indefinite H
    only as NaN, the C a bare code): calling the failing stack row by row, on the checked single
    path, gives the same words on both backends as a single call of that row."""
    for k in range(rows):
        try:
            single_call(tuple(row_of(values, stacked, k)))
        except EvaluationError as exc:
            raise EvaluationError(f"row {k}: {exc}", exc.reason) from None
        except InputError as exc:  # a C code that refuses an argument of this row
            raise InputError(f"row {k}: {exc}") from None
