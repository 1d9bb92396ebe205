"""The ``nnbs`` command line: simulate, demo, codegen, verify, analyze, bench, check-faults."""
from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

__all__ = ["main"]


def _run_dir_name(result) -> str:
    rate = f"-{1 / result.Ts / 1000:g}kHz" if result.Ts else ""
    return f"{result.problem.name}-{result.mode}{rate}"


def run_and_save(scenario, mode: str, out: Path):
    """Simulate ``scenario`` in ``mode``; write metrics.json, trajectory.npz and the figures to
    ``out/<scenario>-<mode>[-<rate>]/``. Returns ``(result, metrics)``."""
    from codegen.files import write_bytes_atomic, write_json_atomic
    from .problem import build_problem
    from .simulate import simulate

    result = simulate(build_problem(scenario), mode)
    metrics = result.metrics()
    run_dir = out / _run_dir_name(result)
    write_json_atomic(run_dir / "metrics.json", metrics)
    buffer = io.BytesIO()
    result.save(buffer)
    write_bytes_atomic(run_dir / "trajectory.npz", buffer.getvalue())
    result.plot(run_dir)
    return result, metrics


def _cmd_simulate(args) -> int:
    from .metrics import format_table
    from .scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.ts is not None:
        scenario = scenario.with_sample_time(args.ts)
    result, metrics = run_and_save(scenario, args.mode, Path(args.out))
    print(format_table([metrics]))
    print(f"wrote {Path(args.out) / _run_dir_name(result)}")
    return 0


#: The runs of ``nnbs demo``: (scenario, mode, sample time override or None).
DEMO_RUNS = (
    ("paper", "sampled", None),
    ("paper", "continuous", None),
    ("paper-literal", "sampled", None),
    ("paper-literal", "sampled", 1e-4),
    ("paper-literal", "continuous", None),
)


def _cmd_demo(args) -> int:
    from codegen.files import write_json_atomic, write_text_atomic
    from .metrics import format_table
    from .scenario import load_scenario
    from .analysis import demo_analysis
    from .verify import demo_verify

    out = Path(args.out)
    all_metrics = []
    for name, mode, ts in DEMO_RUNS:
        scenario = load_scenario(name)
        if ts is not None:
            scenario = scenario.with_sample_time(ts)
        print(f"running {name} {mode}" + (f" at Ts = {ts:g} s" if ts else ""), flush=True)
        all_metrics.append(run_and_save(scenario, mode, out)[1])
    table = format_table(all_metrics)
    write_json_atomic(out / "summary.json", all_metrics)
    print("generating, compiling and verifying the C controller", flush=True)
    verify_table = demo_verify(out)
    print("linearised stability analysis", flush=True)
    analysis_lines = demo_analysis(out)
    write_text_atomic(out / "summary.md", "\n\n".join([table, verify_table, analysis_lines]) + "\n")
    print(table)
    print()
    print(verify_table)
    print()
    print(analysis_lines)
    print(f"wrote {out}/ (per-run folders with metrics.json, trajectory.npz, figures; summary.md)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nnbs", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("simulate", help="simulate one scenario and write metrics, trajectory, figures")
    p.add_argument("--scenario", default="paper", help="paper | paper-literal | FILE.toml")
    p.add_argument("--mode", choices=("sampled", "continuous"), default="sampled")
    p.add_argument("--ts", type=float, default=None, help="override the sample time (s)")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser("demo", help="run the paper scenarios in every mode and print one summary")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.set_defaults(func=_cmd_demo)
    from .bench import add_bench_parser
    from .analysis import add_analyze_parser
    from .checks.pil_cli import add_pil_parser
    from .faults import add_check_faults_parser
    from .verify import add_codegen_parser, add_verify_parser
    add_codegen_parser(sub)
    add_verify_parser(sub)
    add_bench_parser(sub)
    add_check_faults_parser(sub)
    add_analyze_parser(sub)
    add_pil_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .scenario import ScenarioError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as exc:
        print(f"nnbs: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
