"""The campaign throughput benchmark (README "Robustness", ``nnbs campaign --bench``): runs per
second of one campaign on the local pool and on Dask with one and with several worker processes,
measured in one go, each row with its conditions (:mod:`nnbs.bench.load`: the load average before
and after, the CPU seconds of this process and its worker processes, the cores other processes
took), so that a reader can tell capacity from contention on a shared machine. The one-worker
row runs on one core (this process, its scheduler and client, and the worker it forks): one
worker process alone used more than one core (its thread making the next task's noise tables
beside its C thread, the scheduler beside both), so it was no one-core baseline for the scaling
ratio (docs/guides/performance.md, "Both cores")."""
from __future__ import annotations

import os
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable, ClassVar, Iterator

from nnbs.bench.load import Conditions, measuring
from nnbs.outputs import JsonResult
from nnbs.problem import Problem

from .run import campaign_spec, run_campaign
from .spec import CampaignSpec

__all__ = ["ThroughputRow", "ThroughputResult", "measure_throughput"]


@dataclass(frozen=True)
class ThroughputRow:
    """One engine's measurement.

    Parameters
    ----------
    engine : str
        "local", "dask x1", "dask x<workers>".
    runs : int
        Runs of the campaign.
    conditions : Conditions
        Its wall time (start-up of the engine included), CPU seconds (this process and, once the
        cluster has closed, its worker processes), load average before and after, other
        processes' cores.
    cores : int, optional
        The CPUs the row was confined to (None: all of them).
    """

    engine: str
    runs: int
    conditions: Conditions
    cores: int | None = None

    @property
    def seconds(self) -> float:
        """Wall time, s."""
        return self.conditions.wall_s

    @property
    def runs_per_second(self) -> float:
        """Runs per second of wall time."""
        return self.runs / self.seconds

    def line(self) -> str:
        """The row as ``nnbs campaign --bench`` prints it.

        Returns
        -------
        str
            ``   local: 10000 runs in 67.2 s = 149 runs/s (load 0.42 -> 1.98, 133.1 CPU s in 67.2 s, ...)``.
        """
        where = f" on {self.cores} core{'s' * (self.cores > 1)}" if self.cores else ""
        return (f"{self.engine:>8}{where}: {self.runs} runs in {self.seconds:.1f} s = {self.runs_per_second:.0f} runs/s "
                f"({self.conditions.describe()})")

    def to_dict(self) -> dict:
        """The ``bench.json`` row.

        Returns
        -------
        dict
            Engine, runs, seconds, runs/s and the row's conditions (:meth:`Conditions.to_dict`).
        """
        return {"engine": self.engine, "runs": self.runs, "seconds": self.seconds, "cores": self.cores,
                "runs_per_second": self.runs_per_second, "conditions": self.conditions.to_dict()}


@dataclass(frozen=True)
class ThroughputResult(JsonResult):
    """The three rows of one benchmark (``save(dir)`` writes ``bench.json``).

    Parameters
    ----------
    rows : tuple of ThroughputRow
        Local, Dask with one worker, Dask with ``workers``.
    threads : int
        C threads of the local row.
    workers : int
        Worker processes of the last row.
    """

    rows: tuple[ThroughputRow, ThroughputRow, ThroughputRow]
    threads: int
    workers: int
    json_file: ClassVar[str] = "bench.json"

    @property
    def dask_speedup(self) -> float:
        """Dask with ``workers`` workers over Dask with one (runs/s)."""
        return self.rows[2].runs_per_second / self.rows[1].runs_per_second

    @property
    def dask_overhead_vs_local(self) -> float:
        """1 - (Dask with ``workers`` workers) / (local with ``threads`` threads), runs/s."""
        return 1 - self.rows[2].runs_per_second / self.rows[0].runs_per_second

    @property
    def loaded(self) -> bool:
        """True when a row ran while the load average was above the core count (its ratios show
        contention, not the engines)."""
        return any(row.conditions.loaded for row in self.rows)

    def summary(self) -> str:
        """What ``nnbs campaign --bench`` prints.

        Returns
        -------
        str
            The rows and the two ratios.
        """
        note = "; a row ran above the core count: contention, not capacity" if self.loaded else ""
        one = self.rows[1].cores
        return "\n".join([row.line() for row in self.rows]
                         + [f"Dask x{self.workers} / Dask x1{f' (on {one} core)' if one else ''} = "
                            f"{self.dask_speedup:.2f}; Dask x{self.workers} "
                            f"overhead against local ({self.threads} threads) = "
                            f"{100 * self.dask_overhead_vs_local:+.1f} %{note}"])

    def to_dict(self) -> dict:
        """``bench.json``.

        Returns
        -------
        dict
            The rows and the two ratios.
        """
        return {"rows": [row.to_dict() for row in self.rows], "dask_speedup": self.dask_speedup,
                "dask_overhead_vs_local": self.dask_overhead_vs_local, "loaded": self.loaded}


def _threads() -> list[int]:
    """This process's thread ids (``[0]``, the calling thread, where ``/proc`` has none)."""
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


@contextmanager
def on_cores(cores: int | None) -> Iterator[int | None]:
    """Confine this process's threads (and the threads and processes they start meanwhile) to
    its first ``cores`` CPUs, then give them back all they had.

    Parameters
    ----------
    cores : int or None
        CPUs; None, or no fewer than the process has, or no ``os.sched_setaffinity``: unchanged.

    Yields
    ------
    int or None
        ``cores`` when confined, else None.
    """
    allowed = os.sched_getaffinity(0) if hasattr(os, "sched_setaffinity") else set()
    if cores is None or len(allowed) <= cores:
        yield None
        return
    chosen = set(sorted(allowed)[:cores])

    def confine(cpus: set[int]) -> None:
        for tid in _threads():
            try:
                os.sched_setaffinity(tid, cpus)
            except OSError:                      # a thread that has just ended
                pass
    confine(chosen)
    try:
        yield cores
    finally:
        confine(allowed)


def measure_throughput(problem: Problem, spec: CampaignSpec | dict | str | os.PathLike,
                       threads: int = 2, workers: int = 2,
                       progress: Callable[[ThroughputRow], None] | None = None,
                       baseline_cores: int | None = 1) -> ThroughputResult:
    """Run one campaign three times: on the local engine with ``threads`` C threads, on an
    embedded Dask LocalCluster with one worker process (on ``baseline_cores`` CPUs) and with
    ``workers`` of them.

    Parameters
    ----------
    problem : Problem
        The nominal problem (made from a scenario: Dask workers rebuild it).
    spec : CampaignSpec, dict, str or os.PathLike
        The campaign (see :func:`nnbs.campaign.run.campaign_spec`).
    threads, workers : int
        C threads of the local row, worker processes of the last row.
    progress : callable, optional
        Called with each row as it is measured.
    baseline_cores : int or None
        CPUs of the one-worker row (``on_cores`` of this module; None: all).

    Returns
    -------
    ThroughputResult
        The rows and ratios.
    """
    spec = campaign_spec(spec)
    rows = []
    for label, kw, cores in (("local", {"engine": "local", "threads": threads}, None),
                             ("dask x1", {"engine": "dask", "workers": 1}, baseline_cores),
                             (f"dask x{workers}", {"engine": "dask", "workers": workers}, None)):
        with on_cores(cores) as confined, measuring() as probe:
            result = run_campaign(problem, spec, **kw)
        row = ThroughputRow(label, result.runs, probe.conditions, confined)
        rows.append(row)
        if progress is not None:
            progress(row)
    return ThroughputResult(tuple(rows), threads, workers)
