"""The campaign throughput benchmark (README "Robustness", ``nnbs campaign --bench``): runs per
second of one campaign on the local pool and on Dask with one and with several worker processes,
measured in one go, with the load average around each row (on a shared machine other work takes
cores from the campaign) and this process's CPU seconds for the local row."""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Callable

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
    seconds : float
        Wall time, s.
    load_before, load_after : float
        The 1-minute load average before and after.
    cpu_seconds : float or None
        This process's CPU seconds (the local row only).
    """

    engine: str
    runs: int
    seconds: float
    load_before: float
    load_after: float
    cpu_seconds: float | None = None

    @property
    def runs_per_second(self) -> float:
        """Runs per second of wall time."""
        return self.runs / self.seconds

    def line(self) -> str:
        """``   local: 10000 runs in 67.2 s = 149 runs/s, 89.7 CPU s (load average 2.3 -> 2.5)``."""
        cpu = "" if self.cpu_seconds is None else f", {self.cpu_seconds:.1f} CPU s"
        return (f"{self.engine:>8}: {self.runs} runs in {self.seconds:.1f} s = {self.runs_per_second:.0f} "
                f"runs/s{cpu} (load average {self.load_before:.1f} -> {self.load_after:.1f})")

    def to_dict(self) -> dict:
        """The ``bench.json`` row (``cpu_seconds`` on the local row only)."""
        row = {"engine": self.engine, "runs": self.runs, "seconds": self.seconds,
               "runs_per_second": self.runs_per_second, "load_before": self.load_before,
               "load_after": self.load_after}
        return row if self.cpu_seconds is None else {**row, "cpu_seconds": self.cpu_seconds}


@dataclass(frozen=True)
class ThroughputResult:
    """The three rows of one benchmark.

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

    @property
    def dask_speedup(self) -> float:
        """Dask with ``workers`` workers over Dask with one (runs/s)."""
        return self.rows[2].runs_per_second / self.rows[1].runs_per_second

    @property
    def dask_overhead_vs_local(self) -> float:
        """1 - (Dask with ``workers`` workers) / (local with ``threads`` threads), runs/s."""
        return 1 - self.rows[2].runs_per_second / self.rows[0].runs_per_second

    def summary(self) -> str:
        """The rows and the two ratios, as printed by ``nnbs campaign --bench``."""
        return "\n".join([row.line() for row in self.rows]
                         + [f"Dask x{self.workers} / Dask x1 = {self.dask_speedup:.2f}; Dask x{self.workers} "
                            f"overhead against local ({self.threads} threads) = "
                            f"{100 * self.dask_overhead_vs_local:+.1f} %"])

    def to_dict(self) -> dict:
        """``bench.json``: the rows and the two ratios."""
        return {"rows": [row.to_dict() for row in self.rows], "dask_speedup": self.dask_speedup,
                "dask_overhead_vs_local": self.dask_overhead_vs_local}


def measure_throughput(problem: Problem, spec: CampaignSpec | dict | str | os.PathLike,
                       threads: int = 2, workers: int = 2,
                       progress: Callable[[ThroughputRow], None] | None = None) -> ThroughputResult:
    """Run one campaign three times: on the local engine with ``threads`` C threads, on an
    embedded Dask LocalCluster with one worker process and with ``workers`` of them.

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

    Returns
    -------
    ThroughputResult
        The rows and ratios.
    """
    spec = campaign_spec(spec)
    rows = []
    for label, kw in (("local", {"engine": "local", "threads": threads}),
                      ("dask x1", {"engine": "dask", "workers": 1}),
                      (f"dask x{workers}", {"engine": "dask", "workers": workers})):
        load, cpu = os.getloadavg()[0], time.process_time()
        result = run_campaign(problem, spec, **kw)
        row = ThroughputRow(label, result.runs, result.wall_time, load, os.getloadavg()[0],
                            time.process_time() - cpu if label == "local" else None)
        rows.append(row)
        if progress is not None:
            progress(row)
    return ThroughputResult(tuple(rows), threads, workers)
