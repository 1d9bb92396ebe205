"""``nnbs pil``: the processor-in-the-loop run of :mod:`validation.checks.pil` from the command
line (README "Processor in the loop"): prints the table, writes ``pil.json``, exits 1 when a
bound fails and 2 when the run cannot start or the firmware fails."""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from .common import add_out_argument, add_scenario_argument, load_problem_from

__all__ = ["add_parser", "run"]


def run(args) -> int:
    from codegen.build import BuildError
    from codegen.files import write_json_atomic
    from codegen.firmware import FirmwareError, qemu_missing
    from codegen.targets import ToolchainMissing
    from validation.checks.pil import run_pil

    missing = qemu_missing()
    if missing:
        print(f"nnbs pil: {missing}", file=sys.stderr)
        return 2
    problem = load_problem_from(args)
    with tempfile.TemporaryDirectory(prefix="nnbs-pil-") as tmp:
        try:
            result = run_pil(problem, args.work or tmp, args.real, args.opt, args.seconds,
                             args.clock_mhz, timeout=args.timeout)
        except (FirmwareError, BuildError, ToolchainMissing) as exc:
            print(f"nnbs pil: {exc}", file=sys.stderr)
            return 2
    print(result.summary())
    path = write_json_atomic(Path(args.out) / "pil.json", result.to_dict())
    print(f"wrote {path}")
    if not result.ok:
        print("nnbs pil: a bound failed")
    return 0 if result.ok else 1


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("pil", help="processor in the loop: the controller on an emulated Cortex-M4 (QEMU)")
    add_scenario_argument(p)
    p.add_argument("--real", choices=("float", "double"), default="float", help="nnbs_real (default float)")
    p.add_argument("--opt", choices=("Os", "O2"), default="Os", help="firmware optimisation (default Os)")
    p.add_argument("--seconds", type=float, default=None, help="simulated horizon, s (default: the scenario's)")
    p.add_argument("--clock-mhz", type=float, default=168.0,
                   help="core clock for the time-per-step estimate, MHz (default 168)")
    add_out_argument(p, "out", "folder of pil.json")
    p.add_argument("--work", default=None, help="keep sources, firmware and QEMU logs here (default: temporary)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds allowed per exchange (default 10)")
    p.set_defaults(func=run)
