"""``nnbs codegen``: generate the embedded C controller, optionally compile it for a target and
report its sizes, stack use and host time per step."""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from .common import add_out_argument, add_scenario_argument, load_problem_from

__all__ = ["add_parser", "run"]

#: CasADi graphs of the step (kept here so ``--help`` needs no CasADi import; checked against
#: :data:`codegen.options.FORMULATIONS` by the tests).
FORMULATIONS = ("chains", "mx", "sx")


def run(args: argparse.Namespace) -> int:
    from codegen.build import build
    from codegen.options import CodegenOptions
    from codegen.targets import (TARGETS, ToolchainMissing, cross_compile, format_size_table,
                                 step_stack_use, step_time_ns)
    from validation.checks.loop import generate_variant, variant_name

    problem = load_problem_from(args)
    out = Path(args.out)
    name = variant_name(problem, args.real)
    for path in generate_variant(problem, out, args.real, args.formulation):
        print(f"wrote {path}")
    if args.target is None:
        return 0
    with tempfile.TemporaryDirectory(prefix="nnbs-build-") as tmp:
        build(out, name, Path(tmp) / "host")
        ns = step_time_ns(out, name, Path(tmp) / "host")
        if args.target == "host":
            print(f"host: built libnnbs_{name}.so, {ns:.0f} ns/step")
            return 0
        try:
            report = cross_compile(out, name, Path(tmp) / args.target, args.target)
        except ToolchainMissing as exc:
            print(f"nnbs codegen: {exc}")
            return 1
        options = CodegenOptions(real=args.real)
        stacks = {"host": step_stack_use(out, name, Path(tmp) / "stack-host", options.cc, options.cflags),
                  args.target: step_stack_use(out, name, Path(tmp) / "stack-target", *TARGETS[args.target])}
    print(format_size_table([(f"{name} ({args.real})", report, ns)]))
    for target, use in stacks.items():
        print(f"max stack of step ({target}): {use}")
    return 0


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("codegen", help="generate the embedded C controller (and compile for a target)")
    add_scenario_argument(p)
    add_out_argument(p, None, "output folder of the C sources")
    p.add_argument("--real", choices=("double", "float"), default="double",
                   help="nnbs_real; the float variant's name ends in _f32 (quadrotor, quadrotor_f32)")
    p.add_argument("--formulation", choices=FORMULATIONS, default="chains",
                   help="CasADi graph of the step: chains (one function per chain, the default), "
                        "mx (mapped over chains) or sx (fully unrolled)")
    p.add_argument("--target", choices=("host", "cortex-m4"), default=None,
                   help="also compile: host (shared library + ns/step) or a cross target (sizes)")
    p.set_defaults(func=run)
