"""The campaign throughput benchmark (README "Robustness", ``nnbs campaign --bench``): runs per
second of one campaign on the local engine with one and with several threads and on Dask with one
and with several worker processes, measured in one go (in interleaved rounds if asked), each row
with its conditions (:mod:`nnbs.bench.load`: the load average before and after, the CPU seconds
of this process and its worker processes, the cores other processes took), so that a reader can
tell capacity from contention on a shared machine. The one-thread and one-worker rows run on one
core (this process, its scheduler and client, and the worker it forks): one worker process
alone used more than one core (its thread making the next task's noise tables beside its C
thread, the scheduler beside both), so it was no one-core baseline for the scaling ratio
(docs/guides/performance.md, "Both cores")."""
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
    """One engine's measurements, one per round.

    Parameters
    ----------
    engine : str
        "local x1", "local x<threads>", "dask x1", "dask x<workers>".
    runs : int
        Runs of the campaign.
    rounds : tuple of Conditions
        Each round's wall time (start-up of the engine included), CPU seconds (this process and,
        once the cluster has closed, its worker processes), load average before and after, other
        processes' cores.
    cores : int, optional
        The CPUs the row was confined to (None: all of them).
    """

    engine: str
    runs: int
    rounds: tuple[Conditions, ...]
    cores: int | None = None

    @property
    def conditions(self) -> Conditions:
        """The round of median wall time (the lower one of the middle two for an even count)."""
        ordered = sorted(self.rounds, key=lambda c: c.wall_s)
        return ordered[(len(ordered) - 1) // 2]

    @property
    def seconds(self) -> float:
        """Wall time of the median round, s."""
        return self.conditions.wall_s

    @property
    def runs_per_second(self) -> float:
        """Runs per second of wall time (median round)."""
        return self.runs / self.seconds

    def line(self) -> str:
        """The row as ``nnbs campaign --bench`` prints it.

        Returns
        -------
        str
            ``local x2: 1000 runs in 4.5 s = 223 runs/s (load 1.01 -> 1.09, 8.72 CPU s in 4.49 s,
            ...)``,
            with every round's wall time after several rounds.
        """
        where = f" on {self.cores} core{'s' * (self.cores > 1)}" if self.cores else ""
        spread = (f"; median of {len(self.rounds)} rounds: " + ", ".join(f"{c.wall_s:.2f}" for c in self.rounds)
                  + " s") if len(self.rounds) > 1 else ""
        return (f"{self.engine + where:>18}: {self.runs} runs in {self.seconds:.1f} s = {self.runs_per_second:.0f} runs/s "
                f"({self.conditions.describe()}{spread})")

    def to_dict(self) -> dict:
        """The ``bench.json`` row.

        Returns
        -------
        dict
            Engine, runs, the median round's seconds and runs/s, every round's conditions
            (:meth:`Conditions.to_dict`).
        """
        return {"engine": self.engine, "runs": self.runs, "seconds": self.seconds, "cores": self.cores,
                "runs_per_second": self.runs_per_second, "rounds": [c.to_dict() for c in self.rounds]}


@dataclass(frozen=True)
class ThroughputResult(JsonResult):
    """The four rows of one benchmark (``save(dir)`` writes ``bench.json``).

    Parameters
    ----------
    rows : tuple of ThroughputRow
        Local with one thread (on ``baseline_cores``), local with ``threads``, Dask with one
        worker (on ``baseline_cores``), Dask with ``workers``.
    threads : int
        C threads of the second row.
    workers : int
        Worker processes of the last row.
    """

    rows: tuple[ThroughputRow, ThroughputRow, ThroughputRow, ThroughputRow]
    threads: int
    workers: int
    json_file: ClassVar[str] = "bench.json"

    @property
    def local_speedup(self) -> float:
        """Local with ``threads`` threads over local with one (runs/s)."""
        return self.rows[1].runs_per_second / self.rows[0].runs_per_second

    @property
    def dask_speedup(self) -> float:
        """Dask with ``workers`` workers over Dask with one (runs/s)."""
        return self.rows[3].runs_per_second / self.rows[2].runs_per_second

    @property
    def dask_overhead_vs_local(self) -> float:
        """1 - (Dask with ``workers`` workers) / (local with ``threads`` threads), runs/s."""
        return 1 - self.rows[3].runs_per_second / self.rows[1].runs_per_second

    @property
    def loaded(self) -> bool:
        """True when a round ran while the load average was above the core count (its ratios
        show contention, not the engines)."""
        return any(c.loaded for row in self.rows for c in row.rounds)

    def summary(self) -> str:
        """What ``nnbs campaign --bench`` prints.

        Returns
        -------
        str
            The rows and the three ratios.
        """
        note = "; a round ran above the core count: contention, not capacity" if self.loaded else ""
        local_one, dask_one = (f" (on {row.cores} core)" if row.cores else "" for row in (self.rows[0], self.rows[2]))
        return "\n".join([row.line() for row in self.rows]
                         + [f"local x{self.threads} / local x1{local_one} = {self.local_speedup:.2f}; "
                            f"Dask x{self.workers} / Dask x1{dask_one} = {self.dask_speedup:.2f}; "
                            f"Dask x{self.workers} overhead against local x{self.threads} = "
                            f"{100 * self.dask_overhead_vs_local:+.1f} %{note}"])

    def to_dict(self) -> dict:
        """``bench.json``.

        Returns
        -------
        dict
            The rows and the three ratios.
        """
        return {"rows": [row.to_dict() for row in self.rows], "local_speedup": self.local_speedup,
                "dask_speedup": self.dask_speedup, "dask_overhead_vs_local": self.dask_overhead_vs_local,
                "loaded": self.loaded}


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
                       baseline_cores: int | None = 1, rounds: int = 1) -> ThroughputResult:
    """Run one campaign on the local engine with one and with ``threads`` C threads, and on an
    embedded Dask LocalCluster with one worker process and with ``workers`` of them; the
    one-thread and one-worker rows on ``baseline_cores`` CPUs. With several ``rounds`` the four
    are run again, in reverse order every other round (so that a machine that speeds up or slows
    down over the rounds favours no row), and each row reports its median round.

    Parameters
    ----------
    problem : Problem
        The nominal problem (made from a scenario: Dask workers rebuild it).
    spec : CampaignSpec, dict, str or os.PathLike
        The campaign (see :func:`nnbs.campaign.run.campaign_spec`).
    threads, workers : int
        C threads of the second row, worker processes of the last row.
    progress : callable, optional
        Called with each row once its last round is measured.
    baseline_cores : int or None
        CPUs of the one-thread and one-worker rows (``on_cores`` of this module; None: all).
    rounds : int
        Rounds, >= 1.

    Returns
    -------
    ThroughputResult
        The rows and ratios.
    """
    if int(rounds) < 1:
        raise ValueError(f"rounds = {rounds}: must be >= 1")
    spec = campaign_spec(spec)
    plan = (("local x1", {"engine": "local", "threads": 1}, baseline_cores),
            (f"local x{threads}", {"engine": "local", "threads": threads}, None),
            ("dask x1", {"engine": "dask", "workers": 1}, baseline_cores),
            (f"dask x{workers}", {"engine": "dask", "workers": workers}, None))
    measured: list[list[Conditions]] = [[] for _ in plan]
    rows: list[ThroughputRow | None] = [None] * len(plan)    # each set once its last round is in
    for r in range(int(rounds)):
        order = range(len(plan)) if r % 2 == 0 else reversed(range(len(plan)))
        for i in order:
            label, kw, cores = plan[i]
            with on_cores(cores) as confined, measuring() as probe:
                runs = run_campaign(problem, spec, **kw).runs
            measured[i].append(probe.conditions)
            if len(measured[i]) == rounds:
                rows[i] = ThroughputRow(label, runs, tuple(measured[i]), confined)
                if progress is not None:
                    progress(rows[i])
    return ThroughputResult(tuple(rows), threads, workers)
