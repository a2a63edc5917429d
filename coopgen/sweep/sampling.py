"""What a sweep varies: the plant's true parameters, drawn uniformly from a box (by default the
paper's Section VII box between the parameter sets table2 and table3; or the ranges of a TOML file),
and optionally the controllers' gains on a grid (every combination of the values a TOML file
lists). Every grid point runs the same parameter draws, so that gains are compared on the same
plants.

A ranges file::

    [parameters]            # uniform on [low, high]; parameters not named keep the base plant's value
    pi12 = [0.4, 1.2]

A grid file (vectors have one entry per joint, or per parameter for kpi, rho, eps)::

    [gains]
    lam = [[50, 50, 50], [30, 30, 30]]
    kd = [[15, 30, 10], [25, 22, 5]]
"""

from __future__ import annotations

import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError

if TYPE_CHECKING:
    from ..model import Model

BOX = ("table2", "table3")  # Section VII: the parameters lie between these sets
GAINS = ("lam", "kd", "kpi", "rho", "eps")  # what a grid may vary
MAX_GRID = 100_000


@dataclass(frozen=True)
class Sample:
    """One run's inputs: its index, its grid point and the plant's parameters and gains."""

    index: int
    grid: int
    plant: tuple[float, ...]
    gains: tuple[tuple[str, tuple[float, ...]], ...] = ()


def read_table(path: Path, section: str) -> dict[str, Any]:
    """Section ``section`` of a TOML file (one-line errors naming the file and the field)."""
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise InputError(f"{path}: cannot read it ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    unknown = sorted(set(data) - {section})
    if unknown:
        raise InputError(f"{path}: field {unknown[0]!r}: expected only [{section}]")
    table = data.get(section)
    if not isinstance(table, dict) or not table:
        raise InputError(f"{path}: field {section!r}: expected a table with at least one entry")
    return table


def _number(path: Path, field: str, x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise InputError(f"{path}: field {field!r} = {x!r}: expected a finite number")
    return float(x)


def parameter_box(model: Model, ranges: Path | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(low, high, drawn): the box the parameters are drawn from and which ones are drawn."""
    p = model.n_params
    if ranges is None:
        missing = [s for s in BOX if s not in model.param_sets]
        if missing:
            raise InputError(
                f"{model.name!r} has no parameter set {missing[0]!r} (the Section VII box): give --ranges"
            )
        a, b = (model.param_sets[s] for s in BOX)
        return np.minimum(a, b), np.maximum(a, b), np.ones(p, dtype=bool)
    table = read_table(ranges, "parameters")
    low, high, drawn = np.zeros(p), np.zeros(p), np.zeros(p, dtype=bool)
    for name, value in table.items():
        field = f"parameters.{name}"
        if name not in model.param_names:
            raise InputError(f"{ranges}: field {field!r}: {model.name!r} has no parameter {name!r}")
        if not isinstance(value, list) or len(value) != 2:
            raise InputError(f"{ranges}: field {field!r} = {value!r}: expected [low, high]")
        lo, hi = (_number(ranges, field, x) for x in value)
        if lo > hi:
            raise InputError(f"{ranges}: field {field!r} = {value!r}: low > high")
        k = model.param_names.index(name)
        low[k], high[k], drawn[k] = lo, hi, True
    return low, high, drawn


def gain_grid(path: Path | None) -> list[tuple[tuple[str, tuple[float, ...]], ...]]:
    """Every combination of the gains a grid file lists (one empty point without a file)."""
    if path is None:
        return [()]
    table = read_table(path, "gains")
    axes = []
    for name, values in table.items():
        field = f"gains.{name}"
        if name not in GAINS:
            raise InputError(f"{path}: field {field!r}: expected one of {', '.join(GAINS)}")
        if not isinstance(values, list) or not values:
            raise InputError(f"{path}: field {field!r}: expected a list of values (vectors or numbers)")
        points = []
        for value in values:
            vector = value if isinstance(value, list) else [value]
            points.append((name, tuple(_number(path, field, x) for x in vector)))
        axes.append(points)
    if math.prod(len(a) for a in axes) > MAX_GRID:
        raise InputError(f"{path}: the grid has more than {MAX_GRID} points")
    return [tuple(point) for point in itertools.product(*axes)]


def draw_samples(
    model: Model,
    samples: int,
    seed: int,
    base: np.ndarray,
    ranges: Path | None = None,
    grid: Path | None = None,
) -> list[Sample]:
    """The runs of a sweep: ``samples`` parameter draws (numpy's default generator seeded with
    ``seed``) for each grid point; parameters not drawn keep ``base``."""
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise InputError(f"--samples: expected a whole number of runs >= 1, got {samples!r}")
    low, high, drawn = parameter_box(model, ranges)
    rng = np.random.default_rng(seed)
    plants = np.tile(np.asarray(base, dtype=float), (samples, 1))
    plants[:, drawn] = rng.uniform(low[drawn], high[drawn], (samples, int(drawn.sum())))
    points = gain_grid(grid)
    out = []
    for g, point in enumerate(points):
        for i in range(samples):
            out.append(Sample(len(out), g, tuple(float(x) for x in plants[i]), point))
    return out
