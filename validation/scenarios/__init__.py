"""Scenario files: the TOML schema and its rules (:mod:`.schema`, pure data, no CasADi), the plant
models a scenario can name (:mod:`.plants`) and the builder of a scenario's
:class:`~nnbs.problem.Problem` (:mod:`.build`); the shipped ``*.toml`` files live here."""
from __future__ import annotations

import os
from typing import Sequence

from .plants import ChannelSpec, ParameterSpec, PlantModel, PluginError, known_plants, load_plugin
from .schema import ScenarioError, Scenario, load_scenario, parse_scenario, scenario_names, scenario_path

__all__ = ["ScenarioError", "Scenario", "load_scenario", "load_problem", "parse_scenario",
           "scenario_names", "scenario_path", "PlantModel", "ParameterSpec", "ChannelSpec",
           "PluginError", "known_plants", "load_plugin"]


def load_problem(name_or_path: str | os.PathLike | Scenario, plugins: Sequence[PlantModel] = ()):
    """The :class:`~nnbs.problem.Problem` of a shipped scenario (``"paper"``), a ``.toml``
    file or a validated :class:`Scenario`; ``plugins``: plant models besides the built-in and
    installed ones (e.g. from :func:`load_plugin`)."""
    from .build import build_problem
    plants = known_plants(plugins)
    scenario = name_or_path if isinstance(name_or_path, Scenario) else load_scenario(name_or_path, plants)
    return build_problem(scenario, plants)
