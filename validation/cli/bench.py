"""``nnbs bench``: the fast path, the controller step and the alternatives measured side by side.

``python -m nnbs.cli.bench ROW CONFIG`` is the row process :func:`nnbs.bench.runner.run_row`
starts: it measures one row and prints it as one JSON line."""
from __future__ import annotations

import argparse
import json
import sys

from .common import add_command, add_out_argument, check_out_dir, progress

__all__ = ["add_parser", "run", "row_main"]


def run(args: argparse.Namespace) -> int:
    out = check_out_dir(args.out)

    from nnbs.bench import runner
    from nnbs.bench.report import format_table
    from nnbs.bench.rows import FULL, QUICK
    from nnbs.codegen.files import write_json_atomic

    say = progress(args)
    report = runner.run_bench(QUICK if args.quick else FULL, progress=lambda name: say(f"row {name}"))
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


def row_main(argv: list[str]) -> int:
    """The row process: measure row ``ROW`` under the configuration ``CONFIG`` (JSON of a
    :class:`nnbs.bench.rows.BenchConfig`) and print it as one JSON line."""
    from nnbs.bench.rows import ROWS, BenchConfig, measure_row

    parser = argparse.ArgumentParser(prog="python -m nnbs.cli.bench")
    parser.add_argument("row", choices=tuple(ROWS))
    parser.add_argument("config", help="BenchConfig as JSON")
    args = parser.parse_args(argv)
    data = json.loads(args.config)
    cfg = BenchConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})
    print(json.dumps(measure_row(args.row, cfg)))
    return 0


if __name__ == "__main__":
    sys.exit(row_main(sys.argv[1:]))
