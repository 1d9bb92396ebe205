"""Where a campaign's chunks run: :class:`LocalEngine` (this process, the compiled loop's C
thread pool) and :class:`DaskEngine` (an embedded ``distributed.LocalCluster`` or an existing
Dask cluster at a scheduler address). An engine calls ``done(start, values, metrics)`` once per
chunk, in any order; a chunk lost with its worker is rerun by Dask elsewhere."""
from __future__ import annotations

import logging
import socket
import sys
from contextlib import contextmanager
from typing import Iterator, Sequence
from urllib.parse import urlsplit

from nnbs.problem import ProblemError

from .job import LOCAL_ONLY, CampaignJob, ChunkParts, Done, run_chunk, run_chunks, split_runs

__all__ = ["CONNECT_TIMEOUT", "EMBEDDED_CLUSTER_CONFIG", "EngineError", "Engine", "LocalEngine", "DaskEngine",
           "dask_client", "make_engine", "split_tasks", "TASKS_PER_THREAD", "TASK_RUNS", "TAIL_TASKS"]

#: Seconds allowed to reach a scheduler.
CONNECT_TIMEOUT = 5.0


class EngineError(ValueError):
    """An engine that cannot start (a scheduler nobody answers at): one line naming the address."""


def _check_reachable(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Refuse a ``tcp://HOST:PORT`` scheduler that accepts no connection within ``timeout`` s
    (a closed port fails at once instead of after Dask's retries)."""
    parts = urlsplit(address)
    if parts.scheme != "tcp" or parts.hostname is None or parts.port is None:
        return
    try:
        with socket.create_connection((parts.hostname, parts.port), timeout=timeout):
            pass
    except OSError as exc:
        reason = f"no answer within {timeout:g} s" if isinstance(exc, socket.timeout) else exc.strerror or str(exc)
        raise EngineError(f"--scheduler {address}: no Dask scheduler answers there ({reason}); start one "
                          "with 'dask scheduler' or check the address") from None


class Engine:
    """Runs chunks ``(start, stop)`` of a :class:`~nnbs.campaign.job.CampaignJob`; subclasses
    implement :meth:`run`.
    """

    name = "engine"

    def run(self, job: CampaignJob, chunks: Sequence[tuple[int, int]], done: Done) -> None:
        """Run ``chunks`` of ``job``, calling ``done(start, values, metrics)`` once per chunk, in
        any order.

        Parameters
        ----------
        job : CampaignJob
            The campaign.
        chunks : sequence of (int, int)
            ``(first run, last run + 1)``.
        done : callable
            ``done(start, values (n, keys), metrics (n, nm))``.
        """
        raise NotImplementedError

    def describe(self) -> str:
        """One line naming the engine (``local (2 threads)``)."""
        return self.name


class LocalEngine(Engine):
    """Chunks in this process on ``threads`` worker threads that take the next batch of runs of
    any chunk (:func:`~nnbs.campaign.job.run_chunks`).

    Parameters
    ----------
    threads : int
        C threads, >= 1.
    """

    name = "local"

    def __init__(self, threads: int = 1) -> None:
        if int(threads) < 1:
            raise ValueError(f"threads = {threads}: must be >= 1")
        self.threads = int(threads)

    def run(self, job: CampaignJob, chunks: Sequence[tuple[int, int]], done: Done) -> None:
        """See :meth:`Engine.run`."""
        run_chunks(job, chunks, self.threads, done)

    def describe(self) -> str:
        """See :meth:`Engine.describe`."""
        return f"local ({self.threads} thread{'s' * (self.threads > 1)})"


#: Dask settings of the embedded LocalCluster: no statistical profiler (a thread sampling the
#: task's stack every 10 ms), and the event loops' health checks and the memory and system
#: monitors at 1 s, 1 s and 5 s (Dask's defaults: 20 ms, 100 ms, 500 ms). An idle cluster of two
#: workers kept 0.10-0.13 cores busy with Dask's defaults, 0.015-0.018 with these
#: (docs/guides/performance.md, "Both cores"); nobody looks at a dashboard of an embedded cluster.
EMBEDDED_CLUSTER_CONFIG = {"distributed.worker.profile.enabled": False,
                           "distributed.admin.tick.interval": "1s",
                           "distributed.worker.memory.monitor-interval": "1s",
                           "distributed.admin.system-monitor.interval": "5s"}
#: Dask tasks per worker thread at least: chunks are split into tasks of at most
#: ``runs / (threads x TASKS_PER_THREAD)`` runs (their results joined into the chunk's), so that
#: the last tasks of a campaign are short and the workers finish together.
TASKS_PER_THREAD = 8
#: Runs of a task at least (a worker's C thread evaluates four runs at once, see
#: :class:`nnbs.sim.fast.cache.LoopLibraries`).
TASK_RUNS = 16
#: Tasks of :data:`TASK_RUNS` per worker thread at the end of a campaign: the tasks that
#: overlap its last ``threads x TAIL_TASKS x TASK_RUNS`` runs are split to that size, so that a
#: worker that has run out of tasks waits at most for a short one (a 250-run task of the 20 s
#: loop takes about 2 s).
TAIL_TASKS = 4


def split_tasks(chunks: Sequence[tuple[int, int]], threads: int) -> list[tuple[tuple[int, int], int, int]]:
    """The Dask tasks of a campaign's chunks.

    Parameters
    ----------
    chunks : sequence of (int, int)
        ``(start, stop)`` run indices of each chunk.
    threads : int
        Worker threads of the cluster.

    Returns
    -------
    list of ((int, int), int, int)
        ``(chunk, start, stop)`` per task, in order: at most ``runs / (threads x
        TASKS_PER_THREAD)`` runs each, and :data:`TASK_RUNS` where they overlap the last
        ``threads x TAIL_TASKS x TASK_RUNS`` runs.
    """
    size = max(TASK_RUNS, -(-sum(b - a for a, b in chunks) // (threads * TASKS_PER_THREAD)))
    return split_runs(chunks, size, TASK_RUNS, threads * TAIL_TASKS * TASK_RUNS)


@contextmanager
def _quiet_dask_loggers() -> Iterator[None]:
    """Dask's loggers (``distributed.*``) at ERROR while nnbs's embedded cluster lives, here and,
    forked with this process, in its workers. Its start-up logs from its event-loop thread while
    another thread forks the workers: a worker forked while that thread was writing a record to a
    handler's stream (one of the application's, or pytest's) inherits the stream's lock held and
    hangs at its first record of its own. Without the records neither happens."""
    logger = logging.getLogger("distributed")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator:
    """A ``distributed.Client``, closed on exit: of the cluster at ``scheduler``, or of an
    embedded LocalCluster of ``workers`` single-threaded processes (default 2), closed with it.

    The embedded cluster runs with :data:`EMBEDDED_CLUSTER_CONFIG` and Dask's loggers at ERROR
    while it lives, here and in its workers (a worker forked while a thread here writes a log
    record could hang on the stream's lock); on Linux its workers are forked from this process,
    where the campaign is prepared (problem built, loop loaded), so they start in a fraction of a
    second instead of importing everything again.

    Parameters
    ----------
    workers : int, optional
    scheduler : str, optional
        ``"tcp://HOST:PORT"``; one that does not answer raises :class:`EngineError`.

    Yields
    ------
    distributed.Client
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT:g}s")
        except OSError as exc:
            raise EngineError(f"--scheduler {scheduler}: {exc}") from None
        with client:
            yield client
        return
    method = "fork" if sys.platform == "linux" else dask.config.get("distributed.worker.multiprocessing-method")
    with _quiet_dask_loggers():
        with dask.config.set({**EMBEDDED_CLUSTER_CONFIG, "distributed.worker.multiprocessing-method": method}):
            # the scheduler's HTTP server on a free port (with None it takes 8787, or warns)
            cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
            client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
            cluster.close()


class DaskEngine(Engine):
    """Chunks as Dask tasks on an existing cluster or an embedded ``LocalCluster``. Each
    worker process rebuilds the problem from the job's scenario data and compiles the loop once
    (cached in the process, and on disk where workers share a cache folder); a problem built in
    Python has no scenario and is refused. On Linux the embedded cluster's workers are forked
    from this process, which has prepared the campaign: they start with its problem and loop.
    Chunks are split into smaller tasks where that balances the workers (:data:`TASKS_PER_THREAD`);
    each chunk is reported once all of its runs are back.

    Parameters
    ----------
    workers : int, optional
        Single-threaded worker processes of the embedded LocalCluster (default 2).
    scheduler : str, optional
        The address of an existing cluster's scheduler, ``"tcp://HOST:PORT"``: a TCP address that
        accepts no connection within :data:`CONNECT_TIMEOUT` is refused here (:class:`EngineError`).
    """

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        if workers is not None and int(workers) < 1:
            raise ValueError(f"workers = {workers}: must be >= 1")
        self.workers, self.scheduler = workers, scheduler
        if scheduler:
            _check_reachable(scheduler)

    def run(self, job: CampaignJob, chunks: Sequence[tuple[int, int]], done: Done) -> None:
        """See :meth:`Engine.run`."""
        from distributed import as_completed

        if job.scenario is None:
            raise ProblemError(LOCAL_ONLY)
        with dask_client(self.workers, self.scheduler) as client:
            tag = job.ident[:12]
            tasks = split_tasks(chunks, max(1, sum(client.nthreads().values())))
            futures = {client.submit(run_chunk, job, a, b, 1, key=f"nnbs-campaign-{tag}-{a}-{b}", pure=False,
                                     retries=2): (chunk, a) for chunk, a, b in tasks}
            joined = ChunkParts(done)
            for future in as_completed(futures):
                chunk, a = futures[future]
                _, values, metrics = future.result()
                future.release()
                joined.add(chunk, a, values, metrics)

    def describe(self) -> str:
        """See :meth:`Engine.describe`."""
        return f"dask ({self.scheduler})" if self.scheduler else f"dask (LocalCluster, {self.workers or 2} workers)"


def make_engine(engine: str | Engine = "local", threads: int = 1, workers: int | None = None,
                scheduler: str | None = None) -> Engine:
    """An engine by name.

    Parameters
    ----------
    engine : str or Engine
        "local" or "dask" (an Engine is returned as given).
    threads : int
        C threads of "local".
    workers, scheduler
        See :class:`DaskEngine`.

    Returns
    -------
    Engine
    """
    if isinstance(engine, Engine):
        return engine
    if engine == "local":
        return LocalEngine(threads)
    if engine == "dask":
        return DaskEngine(workers, scheduler)
    raise ValueError(f"engine = {engine!r}: must be 'local', 'dask' or an Engine")
