"""Arguments, checks and messages shared by the ``nnbs`` commands, and loading the problem they
name, checked against the run-size limits (no CasADi imported until a command runs)."""
from __future__ import annotations

import argparse
import functools
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Callable

from nnbs.limits import MAX_SAMPLES, run_size_problem

__all__ = ["SCENARIO_HELP", "UsageError", "Parser", "number", "add_command", "add_scenario_argument",
           "add_out_argument", "add_max_samples_argument", "check_out_dir", "check_run_size",
           "progress", "plant_models", "load_scenario_from", "load_problem_from", "load_checked",
           "output_rows"]

SCENARIO_HELP = "paper | paper-literal | FILE.toml"


class UsageError(ValueError):
    """A user-caused error: one line naming the flag or field and what is allowed (exit 2)."""


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Help with "(default: ...)" after every option that has a default worth showing."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default in (None, False, argparse.SUPPRESS) or "%(default)" in (action.help or ""):
            return action.help or ""
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line on stderr (``nnbs demo: error:
    ...``, exit 2) and whose help shows defaults; sub-commands get the same class."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # noqa: D102 - argparse API
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def number(low: float | None = None, high: float | None = None, *, integer: bool = False,
           strict: bool = True) -> Callable[[str], float | int]:
    """An argparse ``type=``: a finite number (or integer) in ``(low, high]`` (``[low, high]``
    with ``strict=False``); the error names the range."""
    kind = "an integer" if integer else "a finite number"
    parts = [] if low is None else [f"{'>' if strict else '>='} {low:g}"]
    parts += [] if high is None else [f"<= {high:g}"]
    rule = f"must be {kind}" + (f" {' and '.join(parts)}" if parts else "")

    def convert(text: str) -> float | int:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: {rule}") from None
        if not math.isfinite(value) or (low is not None and (value < low or (strict and value == low))) \
                or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{text!r}: {rule}")
        return value
    convert.__name__ = "integer" if integer else "number"
    return convert


def add_command(subparsers, name: str, sentence: str) -> argparse.ArgumentParser:
    """A sub-command whose one-line help and whose description are the same plain sentence."""
    return subparsers.add_parser(name, help=sentence, description=sentence[0].upper() + sentence[1:] + ".")


def add_scenario_argument(parser: argparse.ArgumentParser) -> None:
    """``--scenario S`` (default: paper) and ``--plugin FILE.py`` (repeatable)."""
    parser.add_argument("--scenario", default="paper", help=SCENARIO_HELP)
    parser.add_argument("--plugin", action="append", default=[], metavar="FILE.py",
                        help="a Python file whose PlantModel objects a scenario's [plant] model "
                             "may name (imported, i.e. run: only name files you trust)")


def add_out_argument(parser: argparse.ArgumentParser, default: str | None = "out", what: str = "output folder") -> None:
    """``--out DIR``; ``default=None`` makes it required."""
    if default is None:
        parser.add_argument("--out", required=True, help=what)
    else:
        parser.add_argument("--out", default=default, help=what)


def add_max_samples_argument(parser: argparse.ArgumentParser) -> None:
    """``--max-samples N``: the bound on the samples of one run (see :mod:`nnbs.limits`)."""
    parser.add_argument("--max-samples", type=number(1, integer=True, strict=False), default=MAX_SAMPLES,
                        help="refuse a run of more samples than this (T / Ts; its outputs take "
                             "about 1.2 kB per sample in memory)")


def check_out_dir(path: str | os.PathLike, flag: str = "--out") -> Path:
    """``path`` as a folder that exists or can be created, and is writable; raises
    :class:`UsageError` naming ``flag`` otherwise. Nothing is created."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{flag} {path}: is a file, not a folder (give a folder to write into)")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise UsageError(f"{flag} {path}: {probe} is a file, so the folder cannot be created")
    try:
        fd, name = tempfile.mkstemp(prefix=".nnbs-write-test-", dir=probe)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise UsageError(f"{flag} {path}: cannot write in {probe} ({exc.strerror or exc}); give a "
                         "writable folder") from None
    return out


def check_run_size(T: float, dt: float, rows: int, max_samples: int, what: str) -> None:
    """Raise :class:`UsageError` naming ``what`` (the flag or field that set ``dt`` or ``T``) when a
    run over ``T`` s on a ``dt`` s grid is above the limits (see :mod:`nnbs.limits`)."""
    problem = run_size_problem(T, dt, rows, max_samples)
    if problem is not None:
        raise UsageError(f"{what}: {problem}; raise the sample time or shorten the horizon")


def progress(args: argparse.Namespace) -> Callable[[str], None]:
    """``say(text)``: one line ``nnbs <command>: text`` on stderr, nothing with ``--quiet``."""
    def say(text: str) -> None:
        if not getattr(args, "quiet", False):
            print(f"nnbs {args.command}: {text}", file=sys.stderr, flush=True)
    return say


@functools.lru_cache(maxsize=None)
def _plugin_models(paths: tuple[str, ...]) -> tuple:
    """The plant models of the ``--plugin`` files ``paths``, each file imported once per process
    (a command needs the models for the scenario, a derived scenario and the problem)."""
    from nnbs.scenarios import load_plugin
    return tuple(m for path in paths for m in load_plugin(path))


def plant_models(args: argparse.Namespace) -> dict:
    """Name -> plant model: the built-in and installed ones and those of ``--plugin`` files."""
    from nnbs.scenarios import known_plants
    return known_plants(_plugin_models(tuple(map(str, getattr(args, "plugin", [])))))


def load_scenario_from(args: argparse.Namespace):
    """The scenario ``--scenario`` names (its model may come from ``--plugin``)."""
    from nnbs.scenarios import load_scenario
    return load_scenario(args.scenario, plant_models(args))


def load_problem_from(args: argparse.Namespace, scenario=None):
    """The problem of ``scenario`` (default: the one ``--scenario`` names)."""
    from nnbs.scenarios.build import build_problem
    plants = plant_models(args)
    return build_problem(scenario or load_scenario_from(args), plants)


def output_rows(scenario, mode: str) -> int:
    """Numbers stored per output sample of a run of ``scenario`` in ``mode``: the stacked rows
    ``[x; r; u; Uz; z; G_hat]``, plus the states and weights of a continuous run."""
    steps = sum(c.order for c in scenario.channels)
    nu = len(scenario.channels)
    rows = steps + 3 * nu + 2 * steps            # every state belongs to one chain step
    if mode == "continuous":
        net = scenario.network
        nw = sum(2 * (net.centre_count(d) + int(net.bias)) for c in scenario.channels
                 for d in net.input_dims(c.order))
        rows += steps + nw
    return rows


def load_checked(args: argparse.Namespace, mode: str, ts: float | None = None, scenario=None):
    """The problem of ``scenario`` (default: the one ``--scenario`` names) with sample time ``ts``
    (the ``--ts`` flag) if given, refused with a message naming the flag or field, before any
    work, when its run is above the limits of :mod:`nnbs.limits`."""
    from nnbs.limits import integrator_work_problem
    from nnbs.scenarios import ScenarioError

    scenario = scenario or load_scenario_from(args)
    sim = scenario.simulation
    max_samples = getattr(args, "max_samples", MAX_SAMPLES)
    if ts is not None:
        if not ts < sim.T:
            raise UsageError(f"--ts {ts:g}: must be < the horizon T = {sim.T:g} s of scenario {scenario.name}")
        check_run_size(sim.T, ts, output_rows(scenario, "sampled"), max_samples, f"--ts {ts:g}")
        try:
            scenario = scenario.replace({"simulation.Ts": ts}, plant_models(args))
        except ScenarioError as exc:
            raise UsageError(f"--ts {ts:g}: {exc}") from None
    what = f"scenario {scenario.name}: simulation.T = {sim.T:g}"
    dt = sim.continuous.output_dt if mode == "continuous" else scenario.simulation.Ts
    check_run_size(sim.T, dt, output_rows(scenario, mode), max_samples, what)
    if mode == "continuous":
        work = integrator_work_problem(sim.T, sim.continuous.output_dt, sim.continuous.max_steps)
        if work:
            raise UsageError(f"scenario {scenario.name}: simulation.continuous.max_steps = "
                             f"{sim.continuous.max_steps}: {work}")
    return load_problem_from(args, scenario)
