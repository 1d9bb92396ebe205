"""``nnbs campaign``: a robustness campaign on a scenario's problem; runs.csv, summary.json,
summary.md and figures into a folder (all written atomically; ``--resume`` continues an
interrupted one); ``--bench`` prints the engines' throughput (:mod:`nnbs.campaign.throughput`)."""
from __future__ import annotations

import argparse
import sys
import time

from nnbs.limits import MAX_CAMPAIGN_RUNS

from .common import (UsageError, add_command, add_engine_arguments, add_out_argument, add_scenario_argument,
                     check_engine_arguments, check_out_dir, load_scenario_from, number, plant_models)

__all__ = ["add_parser", "run", "Progress"]


class Progress:
    """Prints ``nnbs campaign: done/total runs (x %), r runs/s, ETA s`` to stderr, at most every
    ``every`` seconds and once at the end; nothing when ``quiet``."""

    def __init__(self, quiet: bool = False, every: float = 1.0) -> None:
        self.quiet, self.every, self._last = quiet, every, -1e9

    def __call__(self, done: int, total: int, seconds: float) -> None:
        now = time.perf_counter()
        if self.quiet or (done < total and now - self._last < self.every):
            return
        self._last = now
        rate = done / seconds if seconds > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("nan")
        print(f"nnbs campaign: {done}/{total} runs ({100 * done / max(1, total):.0f} %), {rate:.0f} "
              f"runs/s, ETA {eta:.0f} s", file=sys.stderr, flush=True)


def _bench(args, problem, spec, out) -> int:
    """``--bench``: :func:`nnbs.campaign.measure_throughput`, each row printed as it is measured;
    writes ``bench.json``."""
    from nnbs.campaign import measure_throughput

    result = measure_throughput(problem, spec, args.threads, args.workers,
                                progress=lambda row: print(row.line(), flush=True), rounds=args.rounds)
    print(result.summary().splitlines()[-1])
    result.save(out)
    return 0


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from nnbs.campaign import Checkpoint, campaign_spec, run_campaign
    from nnbs.scenarios import scenario_file

    check_engine_arguments(args)
    if args.rounds != 1 and not args.bench:
        raise UsageError(f"--rounds {args.rounds}: counts the rounds of --bench, which is not given")
    out = check_out_dir(args.out)
    scenario = load_scenario_from(args)
    spec = campaign_spec(args.campaign or scenario_file(args.scenario))  # default: the scenario file's table
    problem = scenario.problem(plant_models(args))
    if args.runs is not None:
        spec = replace(spec, runs=args.runs)                             # --runs is range-checked
    if args.bench:
        return _bench(args, problem, spec, out)
    engine = "dask" if (args.dask or args.scheduler) else "local"
    checkpoint = Checkpoint(out, resume=args.resume,
                            notify=lambda text: print(f"nnbs campaign: {text}", file=sys.stderr, flush=True))
    result = run_campaign(problem, spec, engine=engine, threads=args.threads, workers=args.workers,
                          scheduler=args.scheduler, progress=Progress(args.quiet), checkpoint=checkpoint)
    result.save(out, figures=not args.no_figures)
    checkpoint.clear()
    print(result.report())
    print(f"wrote {out}")
    return 0


def add_parser(subparsers) -> None:
    p = add_command(subparsers, "campaign", "run a robustness campaign of many perturbed closed "
                    "loops, locally or on a Dask cluster, and write runs.csv, a summary and figures")
    add_scenario_argument(p)
    p.add_argument("--campaign", default=None, metavar="FILE",
                   help="paper-robustness, paper-parameters or a FILE.toml with a [campaign] table "
                        "(default: the scenario file's own)")
    add_out_argument(p, default=None, what="output folder (runs.csv, summary.json, summary.md, figures)")
    p.add_argument("--runs", type=number(1, MAX_CAMPAIGN_RUNS, integer=True, strict=False), default=None,
                   help="number of runs instead of the spec's")
    add_engine_arguments(p)
    p.add_argument("--resume", action="store_true", help="continue an interrupted campaign in --out")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--bench", action="store_true",
                   help="measure runs/s: the local engine with 1 and with --threads threads, Dask with 1 "
                        "and with --workers workers")
    p.add_argument("--rounds", type=number(1, 100, integer=True, strict=False), default=1,
                   help="--bench: measure every row this many times, in interleaved rounds, and "
                        "report each row's median (default 1)")
    p.set_defaults(func=run)
