"""Checking array arguments: real numbers, shape and finiteness, with messages that name the
argument. Strings, booleans, complex numbers and objects are refused even where numpy would
convert them (``"1"`` is not a joint angle)."""

from __future__ import annotations

import reprlib
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError

Array = NDArray[np.float64]
NUMERIC_KINDS = "iuf"  # numpy dtype kinds: signed and unsigned integers, floats
_SHOW = reprlib.Repr()
_SHOW.maxstring = _SHOW.maxother = 60
_SHOW.maxlist = _SHOW.maxtuple = 8


def show(x: Any) -> str:
    """A short repr of a value for a one-line message (long lists and strings are cut)."""
    if isinstance(x, np.ndarray):
        return f"array of shape {x.shape} and dtype {x.dtype}"
    return _SHOW.repr(x)


def real_array(x: Any, name: str, expected: str) -> Array:
    """``x`` as a float array of any shape, refusing what is not made of real numbers."""
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError, OverflowError):  # ragged nesting, unconvertible objects
        raise InputError(f"{name}: expected {expected}, got {show(x)}") from None
    if arr.dtype.kind not in NUMERIC_KINDS:
        raise InputError(f"{name}: expected {expected}, got {show(x)}")
    return arr.astype(float)


def as_vector(x: ArrayLike, n: int, name: str) -> Array:
    """``x`` as a float vector of length ``n``; a wrong shape or type or a non-finite entry is an
    :class:`InputError` naming the argument. A (1, n) or (n, 1) array is accepted as a vector."""
    arr = real_array(x, name, f"{n} numbers")
    if arr.shape != (n,):
        if arr.size == n and arr.ndim == 2 and 1 in arr.shape:
            arr = arr.reshape(n)
        else:
            raise InputError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains a non-finite value: {arr.tolist()}")
    return arr


def as_array(x: Any, shape: tuple[int, ...], name: str) -> Array:
    """``x`` as a float array of exactly ``shape`` (vectors as :func:`as_vector`), all finite."""
    if len(shape) == 1:
        return as_vector(x, shape[0], name)
    arr = real_array(x, name, f"an array of shape {shape}")
    if arr.shape != shape:
        raise InputError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains a non-finite value")
    return arr


def as_scalar(x: Any, name: str) -> float:
    """``x`` as one finite float (a Python or numpy number, not a string or a bool)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise InputError(f"{name}: expected a number, got {show(x)}")
    try:
        value = float(x)
    except OverflowError:  # an int beyond the float range
        value = float("inf")
    if not np.isfinite(value):
        raise InputError(f"{name}: must be finite, got {x!r}")
    return value
