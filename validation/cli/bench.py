"""``nnbs bench``: the fast path, the controller step and the alternatives measured side by side."""
from __future__ import annotations

import argparse

from .common import add_command, add_out_argument, check_out_dir, progress

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:
    out = check_out_dir(args.out)

    from nnbs.codegen.files import write_json_atomic
    from nnbs.bench.runner import FULL, QUICK, format_table, run_bench

    say = progress(args)
    report = run_bench(QUICK if args.quick else FULL, progress=lambda name: say(f"row {name}"))
    report["table"] = format_table(report)
    path = write_json_atomic(out / "bench.json", report)
    print(report["table"])
    print(f"wrote {path} ({report['bench_wall_s']:.0f} s)")
    return 0


def add_parser(subparsers) -> None:
    p = add_command(subparsers, "bench", "measure the fast path, the controller step and the "
                    "alternatives side by side, write bench.json and print the table")
    p.add_argument("--quick", action="store_true", help="2 s slow loops and 1 s batch runs "
                   "instead of the full horizons (measured on a 2-core VM: 25-60 s instead of about 2 min)")
    add_out_argument(p, "out", "folder of bench.json")
    p.set_defaults(func=run)
