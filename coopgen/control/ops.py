"""The array operations the control laws use, on numpy arrays and on CasADi expressions, so that
one written law serves the reference loop (numpy) and the composed closed-loop graph (CasADi)."""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np


class NumpyOps:
    """The operations the laws need, on numpy arrays."""

    where = staticmethod(np.where)
    fabs = staticmethod(np.abs)
    fmax = staticmethod(np.maximum)
    fmin = staticmethod(np.minimum)
    tanh = staticmethod(np.tanh)
    logical_and = staticmethod(np.logical_and)
    logical_or = staticmethod(np.logical_or)

    @staticmethod
    def matmul(a: Any, b: Any) -> Any:
        return a @ b

    @staticmethod
    def transpose(a: Any) -> Any:
        return a.T

    @staticmethod
    def norm(a: Any) -> Any:
        return np.linalg.norm(a)


class CasadiOps:
    """The same operations on CasADi SX/MX expressions (column vectors)."""

    where = staticmethod(ca.if_else)
    fabs = staticmethod(ca.fabs)
    fmax = staticmethod(ca.fmax)
    fmin = staticmethod(ca.fmin)
    tanh = staticmethod(ca.tanh)
    logical_and = staticmethod(ca.logic_and)
    logical_or = staticmethod(ca.logic_or)
    matmul = staticmethod(ca.mtimes)
    norm = staticmethod(ca.norm_2)

    @staticmethod
    def transpose(a: Any) -> Any:
        return a.T


NUMPY = NumpyOps()
CASADI = CasadiOps()
