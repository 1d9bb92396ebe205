"""Arguments shared by the ``nnbs`` commands, and loading the problem they name."""
from __future__ import annotations

import argparse

__all__ = ["SCENARIO_HELP", "add_scenario_argument", "add_out_argument", "plant_models",
           "load_scenario_from", "load_problem_from"]

SCENARIO_HELP = "paper | paper-literal | FILE.toml"


def add_scenario_argument(parser: argparse.ArgumentParser) -> None:
    """``--scenario S`` (default: paper) and ``--plugin FILE.py`` (repeatable)."""
    parser.add_argument("--scenario", default="paper", help=SCENARIO_HELP)
    parser.add_argument("--plugin", action="append", default=[], metavar="FILE.py",
                        help="a Python file whose PlantModel objects a scenario's [plant] model "
                             "may name (imported, i.e. run: only name files you trust)")


def add_out_argument(parser: argparse.ArgumentParser, default: str | None = "out", what: str = "output folder") -> None:
    """``--out DIR``; ``default=None`` makes it required."""
    if default is None:
        parser.add_argument("--out", required=True, help=what)
    else:
        parser.add_argument("--out", default=default, help=f"{what} (default: {default})")


def plant_models(args: argparse.Namespace) -> dict:
    """Name -> plant model: the built-in and installed ones and those of ``--plugin`` files."""
    from validation.scenarios import known_plants, load_plugin
    return known_plants([m for path in args.plugin for m in load_plugin(path)])


def load_scenario_from(args: argparse.Namespace):
    """The scenario ``--scenario`` names (its model may come from ``--plugin``)."""
    from validation.scenarios import load_scenario
    return load_scenario(args.scenario, plant_models(args))


def load_problem_from(args: argparse.Namespace, scenario=None):
    """The problem of ``scenario`` (default: the one ``--scenario`` names)."""
    from validation.scenarios.build import build_problem
    plants = plant_models(args)
    return build_problem(scenario or load_scenario_from(args), plants)
