"""Shared fixtures: a fresh generation of the whole tree (done once per session) and an
independent Pinocchio model built from a description."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from pinocchio_twin import pinocchio_model

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "derivation" / "models"
GENERATED = ROOT / "generated"


def generation_env() -> dict[str, str]:
    """The environment `make generate` runs in. PYTHONHASHSEED acts only at interpreter start,
    hence generations run in a subprocess."""
    env = dict(os.environ)
    env["PYTHONHASHSEED"] = "0"
    env.pop("COOPGEN_GENERATED", None)
    return env


@dataclass(frozen=True)
class FreshGeneration:
    first: Path
    second: Path


@pytest.fixture(scope="session")
def fresh_generation(tmp_path_factory: pytest.TempPathFactory) -> FreshGeneration:
    """Two independent generations of every description, run side by side (one per core):
    the golden check compares the first with the committed generated/, the determinism check
    compares the two."""
    base = tmp_path_factory.mktemp("generation")
    outs = [base / "first" / "generated", base / "second" / "generated"]
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "coopgen_derive.generate", "--out", str(out)],
            cwd=ROOT,
            env=generation_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for out in outs
    ]
    logs = [p.communicate()[0] for p in procs]
    for p, log in zip(procs, logs):
        if p.returncode != 0:
            pytest.fail(f"`python -m coopgen_derive.generate` failed (exit {p.returncode}):\n{log}")
    return FreshGeneration(*outs)


@dataclass
class PinocchioArm:
    model: object  # pinocchio.Model
    data: object  # pinocchio.Data


def _pinocchio_arm(path: Path) -> PinocchioArm:
    return PinocchioArm(*pinocchio_model(path))


@pytest.fixture(scope="session")
def pinocchio_arm() -> Callable[[str], PinocchioArm]:
    """``pinocchio_arm("paper-arm")``: the Pinocchio twin of derivation/models/paper-arm.toml."""
    cache: dict[str, PinocchioArm] = {}

    def build(name: str) -> PinocchioArm:
        if name not in cache:
            cache[name] = _pinocchio_arm(MODELS / f"{name}.toml")
        return cache[name]

    return build


def _evaluate_many(model_or_function, *args) -> np.ndarray:
    """``(model, "H", q, pi)`` or ``(casadi_function, q, pi)``: one function at N states at once
    (CasADi's map). Each array argument is (N, k), or (k,) for one value shared by all states;
    returns (N, rows, cols)."""
    import casadi as ca

    if isinstance(model_or_function, ca.Function):
        f = model_or_function
    else:
        f, args = model_or_function.backend.casadi_function(args[0]), args[1:]
    arrays = [np.asarray(a, dtype=float) for a in args]
    count = max(a.shape[0] for a in arrays if a.ndim == 2)
    cols = [np.tile(a[:, None], (1, count)) if a.ndim == 1 else a.T for a in arrays]
    out = np.asarray(f.map(count)(*[ca.DM(c) for c in cols]))
    return out.reshape(f.size1_out(0), count, f.size2_out(0)).transpose(1, 0, 2)


@pytest.fixture(scope="session")
def evaluate_many() -> Callable[..., np.ndarray]:
    """``evaluate_many(model, "H", q, pi)`` with q of shape (N, n) -> (N, n, n)."""
    return _evaluate_many
