"""Arguments shared by the ``nnbs`` commands."""
from __future__ import annotations

import argparse

__all__ = ["SCENARIO_HELP", "add_scenario_argument", "add_out_argument"]

SCENARIO_HELP = "paper | paper-literal | FILE.toml"


def add_scenario_argument(parser: argparse.ArgumentParser) -> None:
    """``--scenario S`` (default: paper)."""
    parser.add_argument("--scenario", default="paper", help=SCENARIO_HELP)


def add_out_argument(parser: argparse.ArgumentParser, default: str | None = "out", what: str = "output folder") -> None:
    """``--out DIR``; ``default=None`` makes it required."""
    if default is None:
        parser.add_argument("--out", required=True, help=what)
    else:
        parser.add_argument("--out", default=default, help=f"{what} (default: {default})")
