"""Scenario files: the TOML schema and its rules (:mod:`.schema`, pure data, no CasADi) and the
builder of the quadrotor :class:`~validation.problem.Problem` (:mod:`.quadrotor`); the shipped
``*.toml`` files live in this folder."""
from .schema import ScenarioError, Scenario, load_scenario, parse_scenario, scenario_names, scenario_path

__all__ = ["ScenarioError", "Scenario", "load_scenario", "parse_scenario", "scenario_names", "scenario_path"]
