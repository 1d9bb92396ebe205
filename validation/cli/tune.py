"""``nnbs tune``: an Optuna study of a scenario's gains on a campaign (README "Tuning"); the study
in ``DIR/study.db`` (``--resume`` continues it), then tuned.toml, trials.csv, report.md,
report.json and figures into ``DIR``, all written at once."""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

from .common import (UsageError, add_command, add_engine_arguments, add_out_argument, add_scenario_argument,
                     check_engine_arguments, check_out_dir,
                     load_scenario_from, number, plant_models, progress)

__all__ = ["add_parser", "run", "StudyProgressPrinter"]


class StudyProgressPrinter:
    """Prints ``nnbs tune: done/total trials, best so far: ..., ETA s`` to stderr after every
    batch; nothing when ``quiet``."""

    def __init__(self, quiet: bool = False) -> None:
        self.quiet = quiet
        self.labels: list[str] = []

    def __call__(self, p) -> None:
        if self.quiet:
            return
        eta = (p.total - p.done) / p.rate if p.rate else math.nan
        best = "none feasible yet"
        if p.best is not None:
            shown = [f"{label} {value:.4g}" for label, value in zip(self.labels, p.best.values)][:3]
            best = f"trial {p.best.number} ({', '.join(shown)}{', ...' if len(self.labels) > 3 else ''})"
        print(f"nnbs tune: {p.done}/{p.total} trials, {p.seconds:.0f} s, best feasible so far: {best}, "
              f"ETA {eta:.0f} s", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    import optuna

    from nnbs.campaign import campaign_spec
    from nnbs.names import name_problem
    from nnbs.scenarios import scenario_file
    from nnbs.tune import load_tune, tune
    from nnbs.tune.objectives import columns

    check_engine_arguments(args)
    if args.name is not None and name_problem(args.name):
        raise UsageError(f"--name {args.name!r}: {name_problem(args.name)}")
    out = check_out_dir(args.out)
    scenario = load_scenario_from(args)
    path = scenario_file(args.scenario)
    spec = load_tune(args.tune or path)                       # default: the scenario file's table
    if args.trials is not None:
        spec = replace(spec, trials=args.trials)
    campaign = campaign_spec(args.campaign or path)
    problem = scenario.problem(plant_models(args))
    say = progress(args)
    printer = StudyProgressPrinter(args.quiet)
    printer.labels = [c.label for c in columns(spec.objectives, problem, spec.source)]
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    out.mkdir(parents=True, exist_ok=True)
    db = out / "study.db"
    if db.exists() and not args.resume:
        say(f"{db}: replacing the study there (--resume continues it)")
    start = time.perf_counter()
    result = tune(problem, campaign, spec, db, engine="dask" if (args.dask or args.scheduler) else "local",
                  threads=args.threads, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                  name=args.name, template=Path(path).read_text(), progress=printer, say=say)
    result.save(out, figures=not args.no_figures)
    print(result.summary(), end="")
    print(f"wrote {out} ({time.perf_counter() - start:.0f} s)")
    return 0


def add_parser(subparsers) -> None:
    p = add_command(subparsers, "tune", "search a scenario's gains with an Optuna study on a robustness "
                    "campaign and check the pick on held-out runs")
    add_scenario_argument(p)
    p.add_argument("--campaign", default=None, metavar="FILE",
                   help="paper-robustness, paper-parameters or a FILE.toml with a [campaign] table "
                        "(default: the scenario file's own)")
    p.add_argument("--tune", default=None, metavar="FILE",
                   help="a FILE.toml with a [tune] table or the name of a shipped one (a .toml file in validation/tune/; "
                        "default: the scenario file's own)")
    p.add_argument("--trials", type=number(1, integer=True, strict=False), default=None,
                   help="trials of the study instead of the table's")
    add_out_argument(p, default=None, what="output folder (study.db, tuned.toml, trials.csv, report.md, "
                                           "report.json, figures)")
    p.add_argument("--name", default=None, help="the tuned scenario's name (default: <scenario>-tuned)")
    add_engine_arguments(p)
    p.add_argument("--resume", action="store_true", help="continue the study in --out/study.db")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=run)
