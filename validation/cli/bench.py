"""``nnbs bench``: the fast path, the controller step and the alternatives measured side by side."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .common import add_out_argument

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:
    from codegen.files import write_json_atomic
    from validation.bench.runner import FULL, QUICK, format_table, run_bench

    report = run_bench(QUICK if args.quick else FULL,
                       progress=lambda name: print(f"bench: {name}", file=sys.stderr, flush=True))
    report["table"] = format_table(report)
    path = write_json_atomic(Path(args.out) / "bench.json", report)
    print(report["table"])
    print(f"wrote {path} ({report['bench_wall_s']:.0f} s)")
    return 0


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("bench", help="measure the fast path, the controller step and the "
                              "alternatives side by side; write bench.json and print the table")
    p.add_argument("--quick", action="store_true", help="shorter horizons for the slow rows and "
                   "the batch runs (< 2 min instead of < 10 min)")
    add_out_argument(p, "out", "folder of bench.json")
    p.set_defaults(func=run)
