"""Scenarios: one closed-loop run as a TOML file (the system, the controller and its gains, the
plant, the path, the disturbances, the time step), its checked schema, the default scenario of
every system, and running one."""

from __future__ import annotations

from .defaults import default_scenario, derived_scenario, paper_scenario, write_default_scenario
from .run import ScenarioRun, prepare, run_scenario
from .scenario import Scenario
from .schema import ScenarioError

__all__ = [
    "Scenario",
    "ScenarioError",
    "ScenarioRun",
    "default_scenario",
    "derived_scenario",
    "paper_scenario",
    "prepare",
    "run_scenario",
    "write_default_scenario",
]
