"""``nnbs analyze``: linearised stability analysis, sample-time limit, margins, describing
function and LQR/PD baselines of a scenario."""
from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_out_argument, add_scenario_argument, load_problem_from

__all__ = ["add_parser", "run"]

#: Dead-zone slope choices (checked against :data:`symbolic.linearize.DEADZONE_SLOPES` by the tests).
DEADZONE_SLOPES = ("exact", "mean", "steepest")


def run(args: argparse.Namespace) -> int:
    from validation.analysis.report import analyze

    result = analyze(load_problem_from(args), deadzone=args.deadzone,
                     simulate=not args.no_simulate)
    out = Path(args.out) / f"{result.problem.name}-analysis"
    result.write(out)
    print("\n".join(result.summary_lines()))
    print(f"wrote {out}/ (analysis.json, analysis.md, figures)")
    return 0


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("analyze", help="linearised stability analysis at hover, Ts limit, "
                                              "margins, describing function, LQR/PD baselines")
    add_scenario_argument(p)
    add_out_argument(p)
    p.add_argument("--deadzone", choices=DEADZONE_SLOPES, default="mean",
                   help="dead-zone slope for a command in the dead band (default: mean)")
    p.add_argument("--no-simulate", action="store_true",
                   help="linear analysis only: skip the scenario run, the Ts checks and the baselines")
    p.set_defaults(func=run)
