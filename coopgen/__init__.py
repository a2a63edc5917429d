"""coopgen runtime: evaluate the generated dynamics, regressors and controllers (no sympy)."""

from .model import Model, available_models, load_model

__all__ = ["Model", "available_models", "load_model"]
__version__ = "0.1.0"
