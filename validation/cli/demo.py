"""``nnbs demo``: the paper scenarios in every mode, then verify and the analysis headlines."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import (add_command, add_max_samples_argument, add_out_argument, check_out_dir, load_problem_from,
                     progress)
from .simulate import run_and_save

__all__ = ["DEMO_RUNS", "add_parser", "run"]

#: The runs of ``nnbs demo``: (scenario, mode, sample time override or None).
DEMO_RUNS = (
    ("paper", "sampled", None),
    ("paper", "continuous", None),
    ("paper-literal", "sampled", None),
    ("paper-literal", "sampled", 1e-4),
    ("paper-literal", "continuous", None),
)


def _verify(out: Path) -> str:
    """Verify "paper" (sources and libraries under ``out/verify``, all or nothing); returns the
    table with its verdict."""
    from nnbs.codegen.files import staged_folder
    from nnbs.checks.verify import verify
    from nnbs.scenarios import load_problem

    with staged_folder(out / "verify") as tmp:
        result = verify(load_problem("paper"), tmp, 10_000)
    return result.summary()


def _analysis(out: Path, say) -> str:
    """Analyse "paper" and "paper-literal" into ``out/<name>-analysis`` (each all or nothing);
    one headline per scenario."""
    from nnbs.analysis.report import analyze
    from nnbs.scenarios import load_problem

    from .analyze import save_analysis

    lines = []
    for name in ("paper", "paper-literal"):
        result = analyze(load_problem(name),
                         progress=lambda text, name=name: say(f"analysis of {name}: {text}"))
        save_analysis(result, out / f"{name}-analysis")
        lines.append(result.headline())
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from nnbs.codegen.files import write_files_atomic
    from nnbs.sim.metrics import format_table

    out = check_out_dir(args.out)
    say = progress(args)
    problems = [load_problem_from(args, name, ts) for name, mode, ts in DEMO_RUNS]
    all_metrics = []
    for (name, mode, ts), problem in zip(DEMO_RUNS, problems):
        print(f"running {name} {mode}" + (f" at Ts = {ts:g} s" if ts else ""), flush=True)
        all_metrics.append(run_and_save(problem, mode, out)[1])
    table = format_table(all_metrics)
    print("generating, compiling and verifying the C controller", flush=True)
    verify_table = _verify(out)
    print("linearised stability analysis", flush=True)
    analysis_lines = _analysis(out, say)
    write_files_atomic({
        out / "summary.json": (json.dumps(all_metrics, indent=2) + "\n").encode(),
        out / "verify.md": (verify_table + "\n").encode(),
        out / "summary.md": ("\n\n".join([table, verify_table, analysis_lines]) + "\n").encode()})
    print(table)
    print()
    print(verify_table)
    print()
    print(analysis_lines)
    print(f"wrote {out}/ (per-run folders with metrics.json, trajectory.npz, figures; summary.md)")
    return 0


def add_parser(subparsers) -> None:
    p = add_command(subparsers, "demo", "run the paper scenarios in every mode, verify the C "
                    "controller, analyse both scenarios and print one summary")
    add_out_argument(p)
    add_max_samples_argument(p)
    p.set_defaults(func=run)
