"""The runtime's error types. Both are ``ValueError`` subclasses, so ``except ValueError`` catches
every refusal of bad input; each message names the function and the argument.

The reasons of an :class:`EvaluationError` are fixed phrases, the same on every backend (the C
API's codes map onto them, see ``coopgen.backends.c``), so that a message reads the same whichever
backend computed it.
"""

from __future__ import annotations

NOT_FINITE = "the result is not finite"
NOT_POSITIVE_DEFINITE = "H(q) is not positive definite for these parameters (no physical body has them)"
NO_CLOSURE = "q is outside the closed chain's workspace (a following arm cannot keep its contact)"
CELL_NO_CLOSURE = "x is out of the cell's reach: a grasp does not close (the arms' inverse kinematics)"

# A cell's coordinates are its object's pose, not joints: the joint-space closed loop and its
# paths do not apply to it; its scenarios have kind = "cell".
CELL_REFUSAL = (
    "{name!r} is a cell (its coordinates are the object's pose): it runs in object space, "
    'coopgen.objectspace.simulate.simulate_cell or a cell scenario (kind = "cell"; '
    "`coopgen simulate --system {name}` runs its default)"
)


class InputError(ValueError):
    """An argument has the wrong shape, a non-finite entry, or a value outside its domain."""


class EvaluationError(ValueError):
    """A generated function's result is not finite, or the parameters make H(q) singular or
    indefinite there: the inputs are valid numbers, but the model has no answer at them.
    ``reason`` is the fixed phrase of what went wrong (one of this module's constants)."""

    def __init__(self, message: str, reason: str = NOT_FINITE):
        super().__init__(message)
        self.reason = reason

    def __reduce__(self):  # noqa: ANN204 - keep the reason when pickled (process pools)
        return (type(self), (str(self), self.reason))
