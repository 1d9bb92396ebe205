"""Batches of the fast path: many runs of one compiled loop in chunks, and their results.

:func:`run_batch` hands chunks of runs to ``threads`` workers, each taking the next chunk when
it has finished one and simulating it in one single-threaded call of the C driver (the GIL
released): no worker waits for another at the end of a chunk, so a core that runs faster (this
machine's two virtual cores do not run at one speed) simply takes more chunks (a C call of
several threads per chunk made both wait for the slower one; docs/guides/performance.md has the
measurements). While it writes a run's outputs the driver also flags the runs that hold a
non-finite value or a state beyond their bound, so Python only slices the output buffers into
results (views, no copies; no CasADi call and no pass over the trajectories per run) and scans
only the flagged runs. Output buffers are pooled per horizon and reused once no result refers to
them (:class:`~nnbs.sim.fast.library.BufferPool`). With enough runs per thread, each thread
evaluates several at once (lanes, :meth:`~nnbs.sim.fast.horizon.CompiledHorizon.library_for`),
and a chunk holds at least one run per lane. CasADi's ``Function.map(n, "thread")`` is not used: with
full trajectories its single-threaded output conversion (``DM`` -> numpy) dominates, and its
nested ``mapaccum`` C copies the state and the outputs at every level of nesting (README,
"Performance", has the measurements).
"""
from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from nnbs.problem import Problem
from nnbs.sim.results import SimulationResult, mark_divergence, split_outputs

from .cache import CompileOptions
from .library import POOL_SIZE, Chunk, ThreadStats
from .workers import on_workers

if TYPE_CHECKING:
    from .horizon import CompiledHorizon

__all__ = ["CHUNK_BYTES", "CHUNKS_PER_THREAD", "chunk_results", "chunk_size", "run_batch", "simulate_batch",
           "worker_share"]

#: Bytes of output buffers per batch chunk (runs go to C in chunks this size, or one run per
#: lane: small enough that the allocator reuses the buffers instead of page-faulting fresh ones
#: in every chunk).
CHUNK_BYTES = 16 << 20
#: Chunks per worker of a batch on several threads at least (where the runs allow): the
#: workers take chunks one after another, so a core that runs faster takes more of them.
CHUNKS_PER_THREAD = 8


def chunk_results(horizon: CompiledHorizon, problems: Sequence[Problem], chunk: Chunk, k0: int = 0) -> list[SimulationResult]:
    """The results of a chunk from its C buffers (views, no copies):
    :func:`~nnbs.sim.results.mark_divergence` only for the runs the C driver flagged.

    Parameters
    ----------
    horizon : CompiledHorizon
        The loop that ran the chunk.
    problems : sequence of Problem
        Its runs.
    chunk : Chunk
        Of :meth:`~nnbs.sim.fast.horizon.CompiledHorizon.simulate_chunk`.
    k0 : int
        Its first sample.

    Returns
    -------
    list of SimulationResult
        As :func:`~nnbs.sim.sampled.simulate_sampled` gives; ``wall_time``: the chunk's wall time
        per run.
    """
    n = len(problems)
    s_blocks, y = chunk.buffers[0][:n], chunk.buffers[1][:n]
    per_run = chunk.seconds / max(1, n)
    results = []
    for i, p in enumerate(problems):
        result = _result(horizon, p, s_blocks[i], y[i], k0, scan=bool(chunk.scan[i]))
        result.wall_time = per_run
        results.append(result)
    return results


def _result(horizon: CompiledHorizon, problem: Problem, s_blocks: np.ndarray, y: np.ndarray, k0: int = 0,
            scan: bool = True) -> SimulationResult:
    """What :func:`~nnbs.sim.sampled.sampled_result` assembles, from the C buffers (views,
    no copies): ``s_blocks`` (N/d + 1, ns) initial and block-end states, ``y`` (N + 1, ny)
    outputs incl. ``t = T``;
    ``scan``: look for divergence (False when the caller has checked the whole chunk)."""
    t, t_w, _ = horizon.grid(k0)
    cols = split_outputs(problem, y)
    nx, nw = problem.plant.nx, problem.controller.layout.nw
    result = SimulationResult(problem, "sampled", t, t_w=t_w, w=s_blocks[:, nx:nx + nw], Ts=problem.Ts, **cols)
    if scan:
        mark_divergence(result)
    return result


def chunk_size(runs: int, threads: int, lanes: int, bytes_per_run: int) -> int:
    """Runs per C call of a batch: at most :data:`CHUNK_BYTES` of output (at least ``lanes``
    runs, a multiple of them), and with several threads small enough that each gets
    :data:`CHUNKS_PER_THREAD` calls (so that a faster core takes more of them).

    Parameters
    ----------
    runs, threads, lanes : int
        Of the batch (lanes: runs one C thread evaluates at once).
    bytes_per_run : int
        Output bytes of one run.

    Returns
    -------
    int
    """
    size = CHUNK_BYTES // max(1, bytes_per_run)
    if threads > 1:
        size = min(size, worker_share(runs, threads))
    return max(lanes, size // lanes * lanes)


def worker_share(runs: int, threads: int) -> int:
    """Runs per call that give each of ``threads`` workers :data:`CHUNKS_PER_THREAD` calls of
    ``runs`` (rounded up).

    Parameters
    ----------
    runs, threads : int

    Returns
    -------
    int
    """
    return -(-runs // (threads * CHUNKS_PER_THREAD))


def run_batch(horizon: CompiledHorizon, problems: Sequence[Problem], threads: int = 1,
              collect: Callable[[SimulationResult], Any] | None = None) -> list:
    """Run many problems of one structure: ``threads`` workers (this thread and ``threads - 1``
    Python threads) each take the next chunk of :func:`chunk_size` runs and simulate it in one
    single-threaded C call (the GIL released), then make its results; no worker waits for
    another between chunks. A reducing ``collect`` (e.g. ``lambda r: r.metrics()``) keeps memory
    at one chunk of trajectories per worker. Sets ``horizon.batch_stats``.

    Parameters
    ----------
    horizon : CompiledHorizon
        Their compiled loop.
    problems : sequence of Problem
    threads : int
        Workers, each one C thread (>= 1).
    collect : callable, optional
        Applied to each :class:`~nnbs.sim.results.SimulationResult`, from the workers, one
        chunk at a time (never two calls at once).

    Returns
    -------
    list
        ``collect(result)`` per problem, in order (default: the results themselves).
    """
    if threads < 1:
        raise ValueError(f"threads = {threads}: must be >= 1")
    start, cpu = time.perf_counter(), time.process_time()
    library = horizon.library_for(len(problems), threads)
    size = chunk_size(len(problems), threads, library[1], horizon.bytes_per_run)
    parts = [problems[k:k + size] for k in range(0, len(problems), size)]
    horizon.grid(0)                                   # made once, before the workers read it
    out: list = [None] * len(parts)
    seconds = [[0.0, 0.0] for _ in range(threads)]    # per worker: in C calls, making results
    stats = [ThreadStats() for _ in range(threads)]
    collecting = threading.Lock()
    keep = max(POOL_SIZE, threads)

    def one_chunk(i: int, w: int) -> None:
        done = horizon.simulate_chunk(parts[i], 1, 0, library=library)
        t0 = time.perf_counter()
        results = chunk_results(horizon, parts[i], done, 0)
        with collecting:
            out[i] = results if collect is None else [collect(r) for r in results]
        del results
        horizon.release(done, keep)
        seconds[w][0] += done.seconds
        seconds[w][1] += time.perf_counter() - t0
        stats[w] += done.threads

    workers = on_workers(len(parts), threads, one_chunk)
    seconds, stats = seconds[:workers], stats[:workers]
    horizon.batch_stats = {"c_s": max(s[0] for s in seconds), "python_s": sum(s[1] for s in seconds),
                           "chunks": len(parts), "lanes": library[1], "workers": workers,
                           "wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu,
                           "c_thread_cpu_s": [sum(s.cpu_s) for s in stats],
                           "c_thread_runs": [sum(s.runs) for s in stats]}
    return [value for values in out for value in values]


def simulate_batch(problems: Sequence[Problem], threads: int = 1,
                   collect: Callable[[SimulationResult], Any] | None = None,
                   options: CompileOptions | None = None) -> list:
    """Run many problems; those with the same structure (see
    :func:`~nnbs.sim.fast.horizon.compile_horizon`: e.g. one
    problem's :meth:`~nnbs.problem.Problem.with_parameters` copies) share one compiled
    library and run on ``threads`` threads.

    Parameters
    ----------
    problems : sequence of Problem
    threads : int
    collect : callable, optional
        Applied to each result (see :func:`run_batch`).
    options : CompileOptions, optional

    Returns
    -------
    list
        ``collect(result)`` per problem, in order.
    """
    from .horizon import compile_horizon      # (horizon imports this module)
    groups: dict[int, list[int]] = {}
    horizons: dict[int, CompiledHorizon] = {}
    for i, problem in enumerate(problems):
        horizon = compile_horizon(problem, options)
        horizons[id(horizon)] = horizon
        groups.setdefault(id(horizon), []).append(i)
    out: list = [None] * len(problems)
    for hid, indices in groups.items():
        values = horizons[hid].run_batch([problems[i] for i in indices], threads, collect)
        for i, value in zip(indices, values):
            out[i] = value
    return out
