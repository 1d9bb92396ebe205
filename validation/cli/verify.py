"""``nnbs verify``: the generated C controller against CasADi and the numpy oracle, at random
points and in the closed loop; exits 1 when a bound fails."""
from __future__ import annotations

import argparse
import tempfile

from .common import add_scenario_argument, load_problem_from

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:
    from validation.checks.verify import format_checks, verify

    problem = load_problem_from(args)
    with tempfile.TemporaryDirectory(prefix="nnbs-verify-") as tmp:
        checks = verify(problem, args.work or tmp, args.points)
    print(format_checks(checks))
    ok = all(c.ok for c in checks)
    if not ok:
        print("nnbs verify: a bound failed")
    return 0 if ok else 1


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("verify", help="compiled C vs CasADi vs numpy; C in the loop; float vs double")
    add_scenario_argument(p)
    p.add_argument("--points", type=int, default=10_000, help="random points (default 10000)")
    p.add_argument("--work", default=None, help="keep sources and libraries here (default: temporary)")
    p.set_defaults(func=run)
