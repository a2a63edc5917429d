"""Checking array arguments: shape and finiteness, with messages that name the argument."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError

Array = NDArray[np.float64]


def as_vector(x: ArrayLike, n: int, name: str) -> Array:
    """``x`` as a float vector of length ``n``; a wrong shape or a non-finite entry is an
    :class:`InputError` naming the argument. A (1, n) or (n, 1) array is accepted as a vector."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected {n} numbers, got {x!r}") from None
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
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected an array of shape {shape}, got {x!r}") from None
    if arr.shape != shape:
        raise InputError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains a non-finite value")
    return arr
