"""The runtime's error types. Both are ``ValueError`` subclasses, so ``except ValueError`` catches
every refusal of bad input; each message names the function and the argument."""

from __future__ import annotations


class InputError(ValueError):
    """An argument has the wrong shape, a non-finite entry, or a value outside its domain."""


class EvaluationError(ValueError):
    """A generated function's result is not finite, or the parameters make H(q) singular or
    indefinite there: the inputs are valid numbers, but the model has no answer at them."""
