"""The paper's appendix regressor exactly as printed, for running a controller on it (the errata
step of the derivation saves it with the "paper" system as the function ``printed_Y``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from ..model import Model

PRINTED_Y = "printed_Y"


def has_printed_regressor(model: Model) -> bool:
    return model.backend.has(PRINTED_Y)


def printed_regressor(model: Model) -> Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """The appendix's Y0(q, q', v0, a0) as printed: ``f(q, qd, v, a) -> 3 x 12``."""
    if not has_printed_regressor(model):
        raise InputError(f"model {model.name!r}: no printed regressor (it has no function {PRINTED_Y!r})")
    f = model.backend.casadi_function(PRINTED_Y)

    def Y(q: np.ndarray, qd: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        return np.asarray(f(q, qd, v, a), dtype=float)

    return Y
