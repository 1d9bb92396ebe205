"""Scenario files: the TOML schema and its rules (:mod:`.schema`, pure data, no CasADi) and the
builder of the :class:`~validation.problem.Problem` of a scenario (:mod:`.quadrotor`); the shipped
``*.toml`` files live in this folder."""
from __future__ import annotations

import os

from .schema import ScenarioError, Scenario, load_scenario, parse_scenario, scenario_names, scenario_path

__all__ = ["ScenarioError", "Scenario", "load_scenario", "load_problem", "parse_scenario",
           "scenario_names", "scenario_path"]


def load_problem(name_or_path: str | os.PathLike | Scenario):
    """The :class:`~validation.problem.Problem` of a shipped scenario (``"paper"``), a ``.toml``
    file or a validated :class:`Scenario`."""
    from .quadrotor import build_problem
    scenario = name_or_path if isinstance(name_or_path, Scenario) else load_scenario(name_or_path)
    return build_problem(scenario)
