"""``nnbs check-faults``: faults in the loop with the C controller and a long soak; exits 1 when
a check fails."""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from .common import add_out_argument, add_scenario_argument, load_problem_from

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:
    from codegen.files import write_json_atomic, write_text_atomic
    from validation.checks.faults import check_faults, format_report, report_json
    from validation.checks.soak import soak_checks

    problem = load_problem_from(args)
    with tempfile.TemporaryDirectory(prefix="nnbs-faults-") as tmp:
        reports, soak_result = check_faults(problem, tmp, args.soak_seconds)
    text = format_report(problem, reports, soak_result)
    ok = all(r.ok for r in reports) and all(passed for _, _, passed in soak_checks(soak_result))
    print(text)
    out = Path(args.out)
    stem = f"check-faults-{problem.name}"
    write_text_atomic(out / f"{stem}.md", text + "\n")
    write_json_atomic(out / f"{stem}.json", report_json(problem, reports, soak_result))
    print(f"wrote {out / stem}.md and .json")
    if not ok:
        print("nnbs check-faults: a check FAILED")
    return 0 if ok else 1


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("check-faults", help="faults in the loop (sensor dropout, stuck "
                              "actuator, disturbance step) and a long soak; prints the table")
    add_scenario_argument(p)
    add_out_argument(p, "out", "folder of check-faults-<scenario>.md/.json")
    p.add_argument("--soak-seconds", type=float, default=3600.0,
                   help="simulated seconds of the soak (default 3600: 3.6 M samples at 1 kHz)")
    p.set_defaults(func=run)
