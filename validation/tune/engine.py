"""Where a study's runs go: :class:`BatchEngine` runs the chunks of one campaign for every
candidate of a batch (their gains are runtime inputs of its one compiled loop) as one batch, in
this process on the compiled loop's C threads or on one Dask client kept open for the whole
study (an embedded ``LocalCluster`` is started once, not per batch). It is also an :class:`~nnbs.campaign.Engine`, so the held-out campaigns run on it."""
from __future__ import annotations

import hashlib
import json
from contextlib import ExitStack
from typing import Mapping, Sequence

import numpy as np

from nnbs.campaign import Engine
from nnbs.campaign.engines import dask_client
from nnbs.campaign.job import LOCAL_ONLY, CampaignJob, prepared, run_chunk
from nnbs.problem import ProblemError

__all__ = ["BatchEngine", "tuning_chunk"]


def _digest(gains: Mapping[str, float] | None) -> str:
    """A short hash of a candidate's gains (names its Dask tasks)."""
    return hashlib.sha256(json.dumps(sorted((gains or {}).items())).encode()).hexdigest()[:12]


def tuning_chunk(job: CampaignJob, start: int, stop: int, threads: int, gains: Mapping[str, float] | None,
                 lanes: bool) -> tuple[int, np.ndarray, np.ndarray]:
    """:func:`nnbs.campaign.job.run_chunk`, with ``lanes`` first loading (or compiling, once per
    process) the loop's lanes library: a study's runs of all its trials are many more than one
    campaign's, so it is worth it where one campaign's runs are not (same metrics bit for bit).

    Parameters
    ----------
    job : CampaignJob
    start, stop : int
        Runs ``start .. stop - 1``.
    threads : int
        C threads.
    gains : mapping of str to float or None
        The candidate's runtime gains.
    lanes : bool

    Returns
    -------
    (int, numpy.ndarray, numpy.ndarray)
        As :func:`~nnbs.campaign.job.run_chunk`.
    """
    if lanes:
        prepared(job).horizon.prepare_lanes()
    return run_chunk(job, start, stop, threads, gains)


def _chunks(job: CampaignJob) -> list[tuple[int, int]]:
    """``(first run, last run + 1)`` of every chunk of ``job``."""
    spec = prepared(job).spec
    return [(a, min(a + spec.chunk, spec.runs)) for a in range(0, spec.runs, spec.chunk)]


class BatchEngine(Engine):
    """Runs the chunks of a campaign for several candidates as one batch.

    Parameters
    ----------
    engine : str
        "local" (this process, ``threads`` C threads) or "dask" (an embedded LocalCluster of
        ``workers`` single-threaded processes, or the cluster at ``scheduler``).
    threads : int
        C threads of "local", >= 1.
    workers : int, optional
        Worker processes of the embedded LocalCluster (default 2).
    scheduler : str, optional
        The address of an existing cluster's scheduler, ``"tcp://HOST:PORT"``.

    Notes
    -----
    Use it as a context manager (or call :meth:`close`): a Dask client and its cluster stay
    open between batches.
    """

    def __init__(self, engine: str = "local", threads: int = 1, workers: int | None = None,
                 scheduler: str | None = None) -> None:
        if engine not in ("local", "dask"):
            raise ValueError(f"engine = {engine!r}: must be 'local' or 'dask'")
        if int(threads) < 1:
            raise ValueError(f"threads = {threads}: must be >= 1")
        if workers is not None and int(workers) < 1:
            raise ValueError(f"workers = {workers}: must be >= 1")
        self.name = engine
        self.threads, self.workers, self.scheduler = int(threads), workers, scheduler
        self._client = None
        self._open = ExitStack()          # the Dask client (and embedded cluster) while open

    def __enter__(self) -> BatchEngine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the Dask client and the embedded cluster, if any."""
        self._open.close()
        self._client = None

    def _dask(self):
        """The client (:func:`nnbs.campaign.engines.dask_client`), made at the first batch."""
        if self._client is None:
            self._client = self._open.enter_context(dask_client(self.workers, self.scheduler))
        return self._client

    def _execute(self, work: Sequence[tuple[CampaignJob, int, int, Mapping[str, float] | None]], done,
                 lanes: bool = False) -> None:
        """Run the chunks ``(job, first run, last run + 1, runtime gains or None)``, calling
        ``done(n, start, values, metrics)`` for chunk ``n`` of ``work`` as it finishes (in any
        order); with ``lanes`` on the loop's lanes library (see :func:`tuning_chunk`)."""
        if self.name == "local":
            for n, (job, a, b, gains) in enumerate(work):
                done(n, *tuning_chunk(job, a, b, self.threads, gains, lanes))
            return
        if any(job.scenario is None for job, *_ in work):
            raise ProblemError(LOCAL_ONLY)
        from distributed import as_completed
        client = self._dask()
        futures = {client.submit(tuning_chunk, job, a, b, 1, gains, lanes, pure=False, retries=2,
                                 key=f"nnbs-tune-{job.ident[:12]}-{_digest(gains)}-{n}-{a}-{b}"): n
                   for n, (job, a, b, gains) in enumerate(work)}
        for future in as_completed(futures):
            done(futures[future], *future.result())
            future.release()

    def run_candidates(self, job: CampaignJob, candidates: Sequence[Mapping[str, float]],
                       lanes: bool = False) -> list[np.ndarray]:
        """Run every run of a campaign for every candidate, all in one batch, on the job's one
        compiled loop (the candidates' gains are its runtime inputs).

        Parameters
        ----------
        job : CampaignJob
            The campaign (prepared in this process).
        candidates : sequence of mapping of str to float
            Per candidate its gains, gain key -> value (see
            :func:`nnbs.campaign.job.run_chunk`; empty: the job's own).
        lanes : bool
            Run on the loop's lanes library (see :func:`tuning_chunk`).

        Returns
        -------
        list of numpy.ndarray
            Per candidate its metrics (runs, nm), rows in run order
            (:data:`nnbs.sim.fast.horizon.METRIC_FIELDS` columns).
        """
        work = [(i, a, b) for i in range(len(candidates)) for a, b in _chunks(job)]
        parts: list[dict[int, np.ndarray]] = [{} for _ in candidates]

        def done(n: int, start: int, values: np.ndarray, metrics: np.ndarray) -> None:
            parts[work[n][0]][start] = metrics
        self._execute([(job, a, b, dict(candidates[i]) or None) for i, a, b in work], done, lanes)
        return [np.concatenate([p[a] for a in sorted(p)]) for p in parts]

    def run(self, job: CampaignJob, chunks: Sequence[tuple[int, int]], done) -> None:
        """See :meth:`nnbs.campaign.Engine.run` (the held-out campaigns)."""
        self._execute([(job, a, b, None) for a, b in chunks], lambda n, *chunk: done(*chunk))

    def describe(self) -> str:
        """One line naming the engine."""
        if self.name == "local":
            return f"local ({self.threads} thread{'s' * (self.threads > 1)})"
        return f"dask ({self.scheduler})" if self.scheduler else f"dask (LocalCluster, {self.workers or 2} workers)"
