"""The ``nnbs`` command line: simulate, demo, codegen, verify, analyze, check-faults, pil, bench, claims."""
from __future__ import annotations

import argparse
import sys

from . import analyze, bench, check_faults, claims, codegen, demo, pil, simulate, verify

__all__ = ["COMMANDS", "build_parser", "main"]

#: The command modules, in the order ``nnbs --help`` lists them; each has ``add_parser(subparsers)``.
COMMANDS = (simulate, demo, codegen, verify, analyze, check_faults, pil, bench, claims)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nnbs", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from validation.problem import ProblemError
    from validation.scenarios import PluginError, ScenarioError
    try:
        return args.func(args)
    except (ScenarioError, PluginError, ProblemError) as exc:
        print(f"nnbs: error: {exc}", file=sys.stderr)
        return 2
