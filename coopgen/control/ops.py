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

    @staticmethod
    def vector(items: Any) -> Any:
        """A vector of scalars and vectors, in order."""
        return np.concatenate([np.atleast_1d(np.asarray(x, dtype=float)).ravel() for x in items])

    @staticmethod
    def matrix(rows: Any) -> Any:
        """A matrix from rows of scalars."""
        return np.array([[float(x) for x in row] for row in rows])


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

    @staticmethod
    def vector(items: Any) -> Any:
        return ca.vertcat(*items)

    @staticmethod
    def matrix(rows: Any) -> Any:
        return ca.vertcat(*[ca.horzcat(*row) for row in rows])


NUMPY = NumpyOps()
CASADI = CasadiOps()
