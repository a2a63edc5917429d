"""The paper's scenario (paper-notes): the two tasks, the figure captions' gains, and the
controllers they configure.

Tool point of arm 1 in its base frame: position 1 = (0.40, -0.30, 0.30) m, position 2 =
(0.40, 0.30, 0.60) m; the line and the semicircle between them; a quintic time law over T = 2 s,
then hold; 0..3 s. Plant: true pi = table2. Adaptive: pi_hat(0) = table3, projection onto
[table2, table3]. Robust: pi0 = table3, rho = table4, eps_i = 1. The computed-torque baseline is
not in the paper: it runs with pi0 = table3 fixed and the adaptive law's Lambda and K_D for the
same path, so that it differs from the adaptive run only in not adapting.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..control import AdaptiveController, ComputedTorqueController, Controller, RobustController
from ..errors import InputError
from ..tasks.paths import LinePath, SemicirclePath, ToolPath

if TYPE_CHECKING:
    from ..model import Model

PAPER_P1 = (0.40, -0.30, 0.30)
PAPER_P2 = (0.40, 0.30, 0.60)
PAPER_T = 2.0  # s
PATHS = ("line", "semicircle")
CONTROLLERS = ("adaptive", "robust", "computed_torque")
DURATION = 3.0  # s
DT = 1e-4  # s

# Figure captions (paper-notes). K_pi has one entry per parameter of Eq. 33.
GAINS: dict[str, dict[str, dict[str, list[float]]]] = {
    "line": {
        "adaptive": {"lam": [50.0] * 3, "kd": [15.0, 30.0, 10.0]},
        "robust": {"lam": [30.0] * 3, "kd": [25.0, 22.0, 5.0]},
    },
    "semicircle": {
        "adaptive": {"lam": [55.0] * 3, "kd": [30.0, 35.0, 8.0]},
        "robust": {"lam": [30.0] * 3, "kd": [25.0, 15.0, 5.0]},
    },
}
KPI = [0.2] * 6 + [2.0, 2.0] + [8.0] * 4
EPS = 1.0
FIGURES = {
    ("line", 0): 2,
    ("line", 1): 3,
    ("line", 2): 4,
    ("semicircle", 0): 5,
    ("semicircle", 1): 6,
    ("semicircle", 2): 7,
}


def paper_path(name: str, p1: ArrayLike = PAPER_P1, p2: ArrayLike = PAPER_P2) -> ToolPath:
    """The paper's two tasks between position 1 and position 2: ``"line"`` or ``"semicircle"``."""
    if name == "line":
        return LinePath(np.asarray(p1, float), np.asarray(p2, float))
    if name == "semicircle":
        return SemicirclePath(np.asarray(p1, float), np.asarray(p2, float))
    raise InputError(f"path {name!r}: expected 'line' or 'semicircle' (or give waypoints)")


def gains(kind: str, path: str) -> dict[str, list[float]]:
    """Lambda and K_D of the figure captions (the computed-torque baseline takes the adaptive
    law's); a user path gets the line's."""
    g = GAINS["line" if path not in GAINS else path]
    return g["adaptive" if kind == "computed_torque" else kind]


def paper_controller(
    model: Model, kind: str, path: str, projection: bool = True, norm_bound: bool = False
) -> Controller:
    """The paper's controller ``kind`` for ``path``, sized to the model's parameters (the first
    entries of K_pi for a model with fewer than twelve)."""
    if kind not in CONTROLLERS:
        raise InputError(f"controller {kind!r}: expected one of {', '.join(CONTROLLERS)}")
    g = gains(kind, path)
    if kind == "adaptive":
        return AdaptiveController(
            lam=g["lam"],
            kd=g["kd"],
            kpi=KPI[: model.n_params],
            pi_hat0="table3",
            pi_lo="table2" if projection else None,
            pi_hi="table3" if projection else None,
        )
    if kind == "robust":
        return RobustController(
            lam=g["lam"], kd=g["kd"], pi0="table3", rho="table4", eps=EPS, norm_bound=norm_bound
        )
    return ComputedTorqueController(lam=g["lam"], kd=g["kd"], pi0="table3")
