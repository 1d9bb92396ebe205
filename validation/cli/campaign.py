"""``nnbs campaign``: a robustness campaign on a scenario's problem; runs.csv, summary.json,
summary.md and figures into a folder (all written atomically; ``--resume`` continues an
interrupted one); ``--bench`` prints the engines' throughput (:mod:`nnbs.campaign.throughput`)."""
from __future__ import annotations

import argparse
import csv
import io
import json
import sys
import time
from pathlib import Path

from .common import (UsageError, add_command, add_out_argument, add_scenario_argument, check_out_dir,
                     load_scenario_from, number, plant_models)

__all__ = ["add_parser", "run", "format_summary", "write_outputs", "Progress"]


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


def _g(v, fmt: str = ".3g") -> str:
    return "-" if v is None else format(v, fmt)


def format_summary(summary: dict) -> str:
    """The campaign summary as Markdown: success rate, RMSE percentiles per channel, the
    sensitivity ranking and the worst runs."""
    s = summary
    lines = [f"campaign on {s['scenario']}: {s['runs']} runs (seed {s['seed']}), "
             f"{s['succeeded']} finished ({100 * (s['success_rate'] or 0):.2f} %), "
             f"RMSE over [{s['window'][0]:g}, {s['window'][1]:g}] s; {s['engine']}, "
             f"{s['wall_time']:.1f} s ({_g(s['runs_per_second'], '.0f')} runs/s)", "",
             "| channel | RMSE p50 | RMSE p90 | RMSE p99 | RMSE max | peak abs u (max) |",
             "|---|---|---|---|---|---|"]
    for name, c in s["channels"].items():
        r = c["rmse"]
        lines.append(f"| {name} | {_g(r['p50'], '.2e')} {c['unit']} | {_g(r['p90'], '.2e')} {c['unit']} | "
                     f"{_g(r['p99'], '.2e')} {c['unit']} | {_g(r['max'], '.2e')} {c['unit']} | "
                     f"{_g(c['peak_u_max'])} {c['input_unit']} |")
    if s["sensitivity"]:
        chans = list(s["channels"])
        lines += ["", "Sensitivity (Spearman rank correlation of each varied key with each channel's RMSE, "
                  "most influential first):", "",
                  "| key | " + " | ".join(chans) + " |", "|---|" + "---|" * len(chans)]
        for key in s["sensitivity_ranking"]:
            lines.append(f"| {key} | " + " | ".join(_g(s["sensitivity"][key][c], "+.2f") for c in chans) + " |")
    if s["failure_ranking"]:
        lines += ["", "Divergence (Spearman rank correlation of each varied key with diverging, most "
                  "influential first): " + ", ".join(f"{k} {s['failure_sensitivity'][k]:+.2f}"
                                                     for k in s["failure_ranking"])]
    lines += ["", f"Worst {len(s['worst'])} runs:", "",
              "| run | status | " + " | ".join(f"RMSE {c}" for c in s["channels"]) + " | values |",
              "|---|---|" + "---|" * len(s["channels"]) + "---|"]
    for w in s["worst"]:
        status = w["status"] if w["diverged_at"] is None else f"{w['status']} at {w['diverged_at']:.4g} s"
        values = ", ".join(f"{k} = {v:.4g}" for k, v in w["values"].items())
        lines.append(f"| {w['run']} | {status} | " + " | ".join(_g(v, ".2e") for v in w["rmse"].values())
                     + f" | {values} |")
    return "\n".join(lines)


def write_outputs(result, out: Path, figures: bool = True) -> list[Path]:
    """runs.csv, summary.json and summary.md in one atomic step, then the figures."""
    from nnbs.codegen.files import write_files_atomic
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(result.header())
    writer.writerows(result.rows())
    summary = result.summary()
    files = {out / "runs.csv": buffer.getvalue().encode(),
             out / "summary.json": (json.dumps({"spec": result.spec, **summary}, indent=2) + "\n").encode(),
             out / "summary.md": (format_summary(summary) + "\n").encode()}
    paths = write_files_atomic(files)
    if figures:
        paths += result.plot(out)
    return paths


def _bench(args, problem, spec) -> int:
    """``--bench``: :func:`nnbs.campaign.measure_throughput`, each row printed as it is measured;
    writes ``bench.json``."""
    from nnbs.codegen.files import write_json_atomic
    from nnbs.campaign import measure_throughput

    result = measure_throughput(problem, spec, args.threads, args.workers,
                                progress=lambda row: print(row.line(), flush=True))
    print(result.summary().splitlines()[-1])
    write_json_atomic(Path(args.out) / "bench.json", result.to_dict())
    return 0


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from nnbs.campaign import Checkpoint, campaign_spec, run_campaign
    from nnbs.scenarios import scenario_file

    if args.dask and args.scheduler:
        raise UsageError("--dask starts a local cluster and --scheduler uses an existing one: give one of them")
    if args.scheduler and not args.scheduler.startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://")):
        raise UsageError(f"--scheduler {args.scheduler}: must be a Dask scheduler address such as "
                         "tcp://HOST:8786")
    out = check_out_dir(args.out)
    scenario = load_scenario_from(args)
    spec = campaign_spec(args.campaign or scenario_file(args.scenario))  # default: the scenario file's table
    problem = scenario.problem(plant_models(args))
    if args.runs is not None:
        spec = replace(spec, runs=args.runs)                             # --runs is range-checked
    if args.bench:
        return _bench(args, problem, spec)
    engine = "dask" if (args.dask or args.scheduler) else "local"
    checkpoint = Checkpoint(out, resume=args.resume)
    result = run_campaign(problem, spec, engine=engine, threads=args.threads, workers=args.workers,
                          scheduler=args.scheduler, progress=Progress(args.quiet), checkpoint=checkpoint)
    write_outputs(result, out, figures=not args.no_figures)
    checkpoint.clear()
    print(format_summary(result.summary()))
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
    p.add_argument("--runs", type=number(1, integer=True, strict=False), default=None,
                   help="number of runs instead of the spec's")
    p.add_argument("--threads", type=number(1, 64, integer=True, strict=False), default=2,
                   help="C threads of the local engine")
    p.add_argument("--dask", action="store_true", help="run on an embedded distributed.LocalCluster")
    p.add_argument("--workers", type=number(1, integer=True, strict=False), default=2,
                   help="worker processes of --dask")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on the existing Dask cluster of this scheduler")
    p.add_argument("--resume", action="store_true", help="continue an interrupted campaign in --out")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--bench", action="store_true",
                   help="measure runs/s: local engine, Dask with 1 and with --workers workers")
    p.set_defaults(func=run)
