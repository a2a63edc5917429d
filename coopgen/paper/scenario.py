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

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..control import AdaptiveController, ComputedTorqueController, Controller, RobustController
from ..errors import InputError
from ..ik import SEED_GRID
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


ESTIMATE_FACTOR = 1.5  # a system without the paper's tables: the controllers' prior is 1.5 x nominal
PAPER_SETS = ("table2", "table3", "table4")


@dataclass(frozen=True)
class Priors:
    """What the controllers start from: ``estimate`` (pi_hat(0), pi0), the adaptive law's
    projection ``box`` and the robust law's bound ``rho``; each a parameter-set name or numbers."""

    estimate: str | tuple[float, ...]
    box: tuple[str | tuple[float, ...], str | tuple[float, ...]]
    rho: str | tuple[float, ...]


def priors(model: Model) -> Priors:
    """The paper's tables where the system has them (Table III, [Table II, Table III], Table IV),
    else 1.5 x the nominal set, the box between the two and a rho that covers the difference."""
    if all(name in model.param_sets for name in PAPER_SETS):
        return Priors("table3", ("table2", "table3"), "table4")
    nominal = model.param_sets["nominal"]
    prior = ESTIMATE_FACTOR * nominal
    box = (tuple(np.minimum(nominal, prior).tolist()), tuple(np.maximum(nominal, prior).tolist()))
    return Priors(tuple(prior.tolist()), box, tuple((1.2 * np.abs(prior - nominal)).tolist()))


def _home(model: Model) -> np.ndarray:
    """A pose of a 3-joint chain inside its workspace and away from singularities: a closed
    chain's nominal pose, else the pose of the IK's seed grid with the largest |det J|."""
    if model.is_cooperative:
        return model.q_nominal
    poses = [np.array(q, dtype=float) for q in itertools.product(SEED_GRID, repeat=3)]
    dets = [abs(np.linalg.det(model.tool_point_jacobian(q))) for q in poses]
    return poses[int(np.argmax(dets))]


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


UNTUNED_LAMBDA = 10.0  # 1/s: the error's time constant on the sliding surface, a system without gains
UNTUNED_DAMPING = 20.0  # 1/s: K_D = this x diag H(home), so sigma decays at about this rate per joint
UNTUNED_KPI = 10.0  # slow adaptation: a start for tuning, not a tuned value


def _gains(model: Model, kind: str, path: str) -> tuple[list[float], list[float], list[float]]:
    """Lambda, K_D and K_pi: the figure captions' for the paper's systems (K_pi's entries repeated
    or cut to the parameter count); for other systems a start scaled to the arm's own inertia, so
    that a wrist with a hundredth of the shoulder's inertia is not driven by the shoulder's gain."""
    if all(name in model.param_sets for name in PAPER_SETS) and model.n == 3:
        g = gains(kind, path)
        return g["lam"], g["kd"], np.resize(KPI, model.n_params).tolist()
    H = model.H(_home(model) if model.n == 3 else model.q_nominal)
    kd = UNTUNED_DAMPING * np.diag(H)
    return [UNTUNED_LAMBDA] * model.n, kd.tolist(), [UNTUNED_KPI] * model.n_params


def paper_controller(
    model: Model,
    kind: str,
    path: str,
    projection: bool = True,
    norm_bound: bool = False,
) -> Controller:
    """The paper's controller ``kind`` for ``path``, sized to the model (the first entries of K_pi
    for a model with fewer than twelve parameters, the entries repeated for more), starting from
    :func:`priors`; a system without the paper's gains gets a start scaled to its inertia."""
    if kind not in CONTROLLERS:
        raise InputError(f"controller {kind!r}: expected one of {', '.join(CONTROLLERS)}")
    sc = priors(model)
    lam, kd, kpi = _gains(model, kind, path)
    if kind == "adaptive":
        return AdaptiveController(
            lam=lam,
            kd=kd,
            kpi=kpi,
            pi_hat0=sc.estimate,
            pi_lo=sc.box[0] if projection else None,
            pi_hi=sc.box[1] if projection else None,
        )
    if kind == "robust":
        return RobustController(lam=lam, kd=kd, pi0=sc.estimate, rho=sc.rho, eps=EPS, norm_bound=norm_bound)
    return ComputedTorqueController(lam=lam, kd=kd, pi0=sc.estimate)
