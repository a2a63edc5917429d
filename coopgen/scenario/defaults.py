"""The default scenario of a system.

- A system folder that holds ``scenario.toml`` (``coopgen derive`` writes one) has that one.
- The paper's systems (those with the paper's parameter sets table2..table4) have the paper's
  case: the line (or the semicircle) between positions 1 and 2, the figure captions' gains, the
  plant at Table II, the estimates starting from Table III (``coopgen.paper.scenario``).
- Any other system gets defaults computed from its model (``start`` and ``gains``): a short pose
  path for an arm of six or more joints (a position path for three to five, a joint path below),
  gains scaled to H along it, estimates from the nominal set, a box of +-30 % around it, and a
  plant 30 % heavier than the controller's start. They are a start for tuning, not tuned.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import CELL_REFUSAL, InputError
from ..paper.scenario import DT, DURATION, EPS, KPI, PAPER_P1, PAPER_P2, PAPER_T, gains
from . import start
from .cell import cell_scenario
from .gains import SPREAD, default_gains
from .scenario import Scenario

if TYPE_CHECKING:
    from ..model import Model

FILE = "scenario.toml"  # a system folder's own default scenario
PAPER_SETS = ("table2", "table3", "table4")
DERIVED_HEADER = (
    "coopgen scenario: run it with `coopgen simulate FILE [--set key=value ...]`.\n"
    "Defaults computed from the model (gains scaled to H along the path, estimates from the\n"
    "nominal set, a +-30 % box): a start for tuning, not tuned."
)


def is_paper_system(model: Model) -> bool:
    """The paper's arm or pair: its parameter sets, and no arm that follows by inverse kinematics
    (the "facing" layout's second arm cannot reach the paper's positions)."""
    coop = model.info.cooperative
    follows = coop is not None and any(arm.joints == "inverse kinematics" for arm in coop.arms)
    return model.n == 3 and all(s in model.param_sets for s in PAPER_SETS) and not follows


def default_scenario(model: Model, path: str | None = None) -> Scenario:
    """The system's default scenario (see the module docstring); ``path`` ("line" or
    "semicircle") picks the paper's case for a paper system."""
    own = model.folder / FILE
    if own.is_file() and path is None:
        return Scenario.load(own)
    if model.kind == "cell":
        if path is not None:
            raise InputError(f"--path {path}: {model.name!r} is a cell; its path is the object's pose path")
        return cell_scenario(model, system=reference_of(model))  # type: ignore[arg-type]
    if is_paper_system(model):
        return paper_scenario(model, path or "line")
    return derived_scenario(model, system=reference_of(model))


def reference_of(model: Model) -> str:
    """How a scenario names ``model``: its name where that finds its folder, else the folder."""
    from ..systems import available_systems

    found = available_systems().get(model.name)
    same = found is not None and Path(found).resolve() == model.folder.resolve()
    return model.name if same else str(model.folder.resolve())


def paper_scenario(model: Model, path: str = "line") -> Scenario:
    """The paper's case on ``path`` with the gains of its figure captions."""
    adaptive = {k: list(v) for k, v in gains("adaptive", path).items()}
    robust = {k: list(v) for k, v in gains("robust", path).items()}
    data: dict[str, Any] = {
        "description": f"the paper's {path} case, gains of the figure captions",
        "system": model.name,
        "controller": "adaptive",
        "duration": DURATION,
        "dt": DT,
        "plant": {"parameters": "table2"},
        "path": {"kind": path, "p1": list(PAPER_P1), "p2": list(PAPER_P2), "T": PAPER_T},
        "adaptive": {
            **adaptive,
            "kpi": list(KPI[: model.n_params]),
            "pi_hat0": "table3",
            "pi_lo": "table2",
            "pi_hi": "table3",
        },
        "robust": {**robust, "pi0": "table3", "rho": "table4", "eps": EPS},
        "computed_torque": {**{k: list(v) for k, v in adaptive.items()}, "pi0": "table3"},
    }
    return Scenario(data, f"the default scenario of {model.name!r}")


def derived_scenario(model: Model, system: str | None = None) -> Scenario:
    """Defaults computed from the model; ``system`` is what the file calls the system (its name,
    or "." for a scenario inside the system's own folder)."""
    if model.kind == "cell":  # its defaults are cell_scenario's: its paths are the object's poses
        raise InputError(f"system {CELL_REFUSAL.format(name=model.name)}")
    path, ref = start.default_path(model)
    pi0 = model.param_sets["nominal"]
    g = default_gains(model, ref, pi0)
    lo, hi = (1 - SPREAD) * pi0, (1 + SPREAD) * pi0
    box = {"pi_lo": np.minimum(lo, hi).tolist(), "pi_hi": np.maximum(lo, hi).tolist()}
    data: dict[str, Any] = {
        "description": "defaults computed from the model: a start for tuning, not tuned",
        "system": system or model.name,
        "controller": "adaptive",
        "duration": path.get("T", path.get("segment", start.T)) + 1.0,
        "dt": g.dt,
        "plant": {"parameters": "nominal", "scale": 1 + SPREAD},
        "path": path,
        "adaptive": {"lam": g.lam, "kd": g.kd, "kpi": g.kpi, "pi_hat0": "nominal", **box},
        "robust": {"lam": g.lam, "kd": g.kd, "pi0": "nominal", "rho": g.rho, "eps": g.eps},
        "computed_torque": {"lam": g.lam, "kd": g.kd, "pi0": "nominal"},
    }
    sc = Scenario(data, f"the default scenario of {model.name!r}")
    sc.header = DERIVED_HEADER
    return sc


def write_default_scenario(model: Model) -> Scenario:
    """Compute the defaults and write them into the system's folder as ``scenario.toml``."""
    cell = model.kind == "cell"
    sc = cell_scenario(model, system=".") if cell else derived_scenario(model, system=".")  # type: ignore[arg-type]
    sc.folder = model.folder.resolve()
    sc.save(model.folder / FILE)
    return sc
