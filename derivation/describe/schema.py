"""The closed schema of description files: the keys each table may hold and the numeric ranges.

A key outside its table's list is an error with the nearest allowed key (a misspelt ``rpY`` must
not silently drop a joint rotation). Tables whose keys are names the file chooses (``quantities``,
``param_sets``, ``parameters.expressions``) are checked by the name pattern instead (names.py).

The ranges are sanity bounds for a robot on a bench or a factory floor, wide enough for any real
arm and narrow enough to catch a unit slip (millimetres for metres, degrees for radians) or an
overflow (``l2 = 1e300``) before it reaches the derivation.
"""

from __future__ import annotations

import difflib
import math

INERTIA_KEYS = ("xx", "yy", "zz", "xy", "xz", "yz")

ARM_KEYS = (
    "kind",
    "name",
    "title",
    "gravity",
    "quantities",
    "links",
    "tool",
    "ik",
    "parameters",
    "param_sets",
)
LINK_KEYS = ("name", "joint", "mass", "com", "inertia")
JOINT_KEYS = ("name", "origin", "rpy", "axis", "type", "limits")
JOINT_LIMIT_KEYS = ("lower", "upper", "velocity", "effort")
TOOL_KEYS = ("link", "point", "rpy")
IK_KEYS = ("branch_joint", "branch_sign")
PARAMETER_KEYS = ("names", "expressions")
COOPERATIVE_KEYS = (
    "kind",
    "name",
    "title",
    "gravity",
    "quantities",
    "arms",
    "object",
    "grasps",
    "friction",
    "parameters",
    "param_sets",
)
ARM_ENTRY_KEYS = ("name", "description", "base")
POSE_KEYS = ("origin", "rpy")
OBJECT_KEYS = ("mass", "com", "inertia", "motion", "nominal")
GRASP_KEYS = ("arm", "type", "at")
FRICTION_KEYS = ("mu",)

JOINT_TYPES = ("revolute", "prismatic")

# Physical ranges (SI units). A link of the largest industrial arms weighs about a tonne and
# reaches a few metres; the bounds leave two orders of magnitude above that.
MAX_LENGTH = 100.0  # m: every origin, offset, CoM, tool point and grasp point coordinate
MAX_MASS = 1e5  # kg
MAX_INERTIA = 1e5  # kg m^2: every entry of an inertia tensor about the CoM
MAX_GRAVITY = 100.0  # m/s^2 (Earth 9.81, Jupiter 24.8)
MAX_ANGLE = 4 * math.pi  # rad: two turns either way; 90 (degrees written as radians) is refused
MAX_QUANTITY = 1e6  # |value| of a named quantity
MAX_PARAMETER_VALUE = 1e12  # |entry| of a parameter set
MAX_JOINT_POSITION = 100.0  # rad or m: a joint limit
MAX_JOINT_VELOCITY = 1e3  # rad/s or m/s
MAX_JOINT_EFFORT = 1e6  # N m or N
MAX_FRICTION = 10.0  # Coulomb coefficient (rubber on rubber is about 1)

# Sizes: the symbolic derivation's cost grows steeply with the joints, and no file needs more.
MAX_LINKS = 16
MAX_ARMS = 8
MAX_QUANTITIES = 256
MAX_PARAMETERS = 256
MAX_PARAM_SETS = 64
MAX_TITLE = 200  # characters
MAX_FILE_BYTES = 1 << 20  # a description is a few kB of text


def unknown_key(table: dict, allowed: tuple[str, ...]) -> tuple[str, str] | None:
    """The first key of ``table`` not in ``allowed`` and why, with the nearest allowed key."""
    for key in table:
        if key in allowed:
            continue
        shown = str(key)
        lowered = {a.lower(): a for a in allowed}
        near = [lowered[shown.lower()]] if shown.lower() in lowered else []
        near = near or difflib.get_close_matches(shown, allowed, n=1, cutoff=0.6)
        hint = f"; did you mean '{near[0]}'?" if near else ""
        listed = ", ".join(allowed[:12]) + (", ..." if len(allowed) > 12 else "")
        return shown, f"unknown key{hint} (allowed: {listed})"
    return None
