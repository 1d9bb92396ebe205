"""``nnbs demo``: the paper scenarios in every mode, then verify and the analysis headlines."""
from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_out_argument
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
    """Verify "paper" (sources and libraries under ``out/verify``); writes verify.md."""
    from codegen.files import write_text_atomic
    from validation.checks.verify import format_checks, verify
    from validation.scenarios import load_problem

    checks = verify(load_problem("paper"), out / "verify", 10_000)
    text = format_checks(checks) + ("\n" if all(c.ok for c in checks) else "\nverify: a bound FAILED\n")
    write_text_atomic(out / "verify.md", text)
    return text


def _analysis(out: Path) -> str:
    """Analyse "paper" and "paper-literal" into ``out/<name>-analysis``; one headline per scenario."""
    from validation.analysis.report import analyze
    from validation.scenarios import load_problem

    lines = []
    for name in ("paper", "paper-literal"):
        result = analyze(load_problem(name))
        result.write(out / f"{name}-analysis")
        lines.append(result.headline())
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from codegen.files import write_json_atomic, write_text_atomic
    from validation.scenarios import load_scenario
    from validation.scenarios.build import build_problem
    from validation.sim.metrics import format_table

    out = Path(args.out)
    all_metrics = []
    for name, mode, ts in DEMO_RUNS:
        scenario = load_scenario(name)
        if ts is not None:
            scenario = scenario.replace({"simulation.Ts": ts})
        print(f"running {name} {mode}" + (f" at Ts = {ts:g} s" if ts else ""), flush=True)
        all_metrics.append(run_and_save(build_problem(scenario), mode, out)[1])
    table = format_table(all_metrics)
    write_json_atomic(out / "summary.json", all_metrics)
    print("generating, compiling and verifying the C controller", flush=True)
    verify_table = _verify(out)
    print("linearised stability analysis", flush=True)
    analysis_lines = _analysis(out)
    write_text_atomic(out / "summary.md", "\n\n".join([table, verify_table, analysis_lines]) + "\n")
    print(table)
    print()
    print(verify_table)
    print()
    print(analysis_lines)
    print(f"wrote {out}/ (per-run folders with metrics.json, trajectory.npz, figures; summary.md)")
    return 0


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("demo", help="run the paper scenarios in every mode and print one summary")
    add_out_argument(p)
    p.set_defaults(func=run)
