"""``nnbs simulate``: one scenario in one mode; metrics, trajectory and figures into a run folder."""
from __future__ import annotations

import argparse
import io
from pathlib import Path

from .common import (add_out_argument, add_scenario_argument, load_problem_from, load_scenario_from,
                     plant_models)

__all__ = ["add_parser", "run", "run_and_save"]


def _run_dir_name(result) -> str:
    rate = f"-{1 / result.Ts / 1000:g}kHz" if result.Ts else ""
    return f"{result.problem.name}-{result.mode}{rate}"


def run_and_save(problem, mode: str, out: Path):
    """Simulate ``problem`` in ``mode``; write metrics.json, trajectory.npz and the figures to
    ``out/<name>-<mode>[-<rate>]/``. Returns ``(result, metrics, run folder)``."""
    from codegen.files import write_bytes_atomic, write_json_atomic
    from validation.sim import simulate

    result = simulate(problem, mode)
    metrics = result.metrics()
    run_dir = out / _run_dir_name(result)
    write_json_atomic(run_dir / "metrics.json", metrics)
    buffer = io.BytesIO()
    result.save(buffer)
    write_bytes_atomic(run_dir / "trajectory.npz", buffer.getvalue())
    result.plot(run_dir)
    return result, metrics, run_dir


def run(args: argparse.Namespace) -> int:
    from validation.sim.metrics import format_table

    scenario = load_scenario_from(args)
    if args.ts is not None:
        scenario = scenario.replace({"simulation.Ts": args.ts}, plant_models(args))
    _, metrics, run_dir = run_and_save(load_problem_from(args, scenario), args.mode, Path(args.out))
    print(format_table([metrics]))
    print(f"wrote {run_dir}")
    return 0


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="simulate one scenario and write metrics, trajectory, figures")
    add_scenario_argument(p)
    p.add_argument("--mode", choices=("sampled", "continuous"), default="sampled")
    p.add_argument("--ts", type=float, default=None, help="override the sample time (s)")
    add_out_argument(p)
    p.set_defaults(func=run)
