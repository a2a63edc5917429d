"""The description's joint limits against a planned reference, before anything runs: a position
outside [lower, upper] or a speed beyond the velocity limit at any sample refuses the path with
the time, the joint and the value. Effort limits act during the run instead (``saturate``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .reference import JointReference, TrajectoryError

if TYPE_CHECKING:
    from ..model import Model


class JointLimitError(TrajectoryError):
    """A reference that leaves a joint's range or exceeds its speed limit; ``joint`` is its name."""

    def __init__(self, message: str, t: float, point: np.ndarray, joint: str):
        super().__init__(message, t, point)
        self.joint = joint


def check_joint_limits(model: Model, ref: JointReference, name: str) -> None:
    """Raise :class:`JointLimitError` at the first sample of ``ref`` outside a limit."""
    lim = model.limits
    units = ["rad" if kind == "revolute" else "m" for kind in model.joint_types]
    low, high = ref.q < lim.lower, ref.q > lim.upper
    fast = np.abs(ref.qd) > lim.velocity
    bad = low | high | fast
    if not np.any(bad):
        return
    k = int(np.argmax(np.any(bad, axis=1)))
    j = int(np.argmax(bad[k]))
    joint, unit = model.joint_names[j], units[j]
    where = f"path {name!r}: joint {joint!r} (joint {j + 1})"
    if fast[k, j]:
        what = (
            f"moves at {ref.qd[k, j]:.4g} {unit}/s, beyond its velocity limit {lim.velocity[j]:.4g} {unit}/s"
        )
    else:
        what = (
            f"leaves its range [{lim.lower[j]:.4g}, {lim.upper[j]:.4g}] {unit}: q = {ref.q[k, j]:.4g} {unit}"
        )
    raise JointLimitError(f"{where} {what} at t = {ref.t[k]:.4f} s", float(ref.t[k]), ref.p[k], joint)
