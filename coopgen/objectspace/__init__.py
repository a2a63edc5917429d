"""Cells in object space: two arms holding one object, with the object's pose as coordinates.

:class:`CellModel` is what ``coopgen.load_model`` returns for a system of kind "cell"; the other
modules give the SO(3) geometry, object-space controllers, pose references and closed loops.
"""

from .model import CellModel

__all__ = ["CellModel"]
