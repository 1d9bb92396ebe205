"""Compiled fast path of the sampled-data closed loop (README, Deviations): one run, and the
entry points of batches.

One sample of the loop (plant RK4 + controller step, :func:`nnbs.sim.sampled.sampled_step_function`)
is generated as C by CasADi, its time-only parts (references, disturbances: sin/cos of ``t``)
split off by ``casadi.extract_parametric`` into a *feature* Function of ``t`` that is evaluated
once per time grid (vectorised over the samples) and shared by every run of a batch; the C sample
function reads the features of its sample instead of ``t`` (the same operations on the same
numbers: results are bit for bit those of the CasADi virtual machine). A C driver compiled into
the same library runs the N-sample recursion, writing every sample's outputs straight into numpy
buffers, for many runs on a pool of POSIX threads inside one ``ctypes`` call (the GIL released);
the sample after the last one is evaluated too, so the last row (the controller outputs at
``t = T``) comes from C as well. Results are the same :class:`~nnbs.sim.results.SimulationResult`
as :func:`~nnbs.sim.sampled.simulate_sampled`.

**Cache** (:mod:`nnbs.sim.fast.cache`): problems that differ only in parameter values, ``x0``,
``w0``, ``T``, ``name`` or ``divergence_bound`` share one library, kept in-process and on disk.
**Batch** (:mod:`nnbs.sim.fast.batch`): chunks on the C thread pool, results as views of the
output buffers; **lanes**: large calls evaluate several runs at once per thread
(:mod:`nnbs.codegen.lanes`) through a second library. **Metrics only**
(:mod:`nnbs.sim.fast.metrics`): :meth:`CompiledHorizon.run_metrics` keeps no trajectory and
computes per run what :meth:`~nnbs.sim.results.SimulationResult.metrics` computes from a full
run, equal bit for bit. **Sensor and actuator models** (:class:`~nnbs.sim.loop.LoopModel`) are
compiled into the sample function; the noise of each run is a per-sample input table.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import casadi as ca
import numpy as np

from nnbs.problem import Problem
from nnbs.sim.loop import LoopModel, NoiseStream
from nnbs.sim.results import SimulationResult, output_rows
from nnbs.sim.sampled import block_length

from .batch import chunk_results, run_batch, simulate_batch
from .cache import COMPILE_COUNT, CompileOptions, LoopLibraries, library_key, load_library, sample_parts
from .inputs import LoopInputs
from .library import POOL_SIZE, BufferPool, Chunk, LoopLibrary, ThreadStats, Window
from .metrics import FAILURES, METRIC_FIELDS, metric_columns, metrics_layout

__all__ = ["CompileOptions", "CompiledHorizon", "library_key", "compile_horizon",
           "simulate_fast", "simulate_batch", "sample_parts", "COMPILE_COUNT", "METRIC_FIELDS",
           "FAILURES"]



class CompiledHorizon:
    """The compiled N-sample loop of one problem structure (made by :func:`compile_horizon`).

    Parameters
    ----------
    problem : Problem
        The problem it was built for (the default of :meth:`run`).
    key : str
        Library key (:func:`~nnbs.sim.fast.cache.library_key`).
    library : LoopLibrary
    compile_time : float
        Seconds spent generating and compiling in this process (0.0 when loaded from a cache).
    features : casadi.Function
        The time features ``(t) -> e``.
    loop : LoopModel, optional
        Sensor and actuator models compiled into the loop.
    options : CompileOptions, optional
        How it was compiled (its lanes library, for large batches, is compiled the same way).

    Attributes
    ----------
    block_length : int
        Samples per weight snapshot.
    """

    def __init__(self, problem: Problem, key: str, library: LoopLibrary, compile_time: float,
                 features: ca.Function, loop: LoopModel | None = None,
                 options: CompileOptions | None = None) -> None:
        self.problem = problem
        #: The sensor and actuator models compiled into this loop (see :mod:`nnbs.sim.loop`).
        self.loop = loop or LoopModel()
        self.key = key
        self.compile_time = self._compile_time = compile_time
        self.options = options or CompileOptions()
        self._lib = library
        self._libraries = LoopLibraries(problem, self.options, self.loop, library)
        self._features = features
        self._features_map: ca.Function | None = None
        self.block_length = block_length(problem.samples)
        self._grids: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._inputs = LoopInputs(problem, self.loop)
        self._ns = self._inputs.ns
        self._ny = output_rows(problem)
        #: Of the last :meth:`run_batch`: ``c_s`` seconds in the C calls (summed over a worker's
        #: chunks, the largest of the workers), ``python_s`` seconds assembling and collecting
        #: results (all workers), ``wall_s``, ``cpu_s`` (process CPU time, all threads),
        #: ``chunks``, ``workers``, ``lanes`` (runs per thread at once), and from the C pool's own
        #: counters ``c_thread_cpu_s`` (CPU seconds of each worker's C thread) and
        #: ``c_thread_runs``.
        self.batch_stats: dict[str, Any] = {}
        #: What the C threads of the last :meth:`run_metrics` did (the pool's own counters).
        self.metrics_threads = ThreadStats()
        N, d = problem.samples, self.block_length
        self._pool = BufferPool(((N // d + 1, self._ns), (N + 1, self._ny)))   # of earlier runs

    def grid(self, k0: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The time grid of the run starting at sample ``k0`` (the last few grids are kept).

        Parameters
        ----------
        k0 : int
            First sample.

        Returns
        -------
        t : ndarray (N + 1,)
            Sample times ``(k0 + k) Ts``, s (read-only, as the others).
        t_w : ndarray (N/d + 1,)
            Weight-snapshot times, s.
        e : ndarray (N + 1, ne)
            Time features.
        """
        grid = self._grids.get(k0)
        if grid is None:
            N, d = self.problem.samples, self.block_length
            t = (k0 + np.arange(N + 1)) * self.problem.Ts
            if self._features_map is None:
                self._features_map = self._features.map(N + 1)
            # evaluated straight into numpy memory (CasADi's column-major (ne, N + 1) output is
            # the row-major (N + 1, ne) table)
            e = np.empty((N + 1, self._features.nnz_out(0)))
            buf, evaluate = self._features_map.buffer()
            buf.set_arg(0, memoryview(t))
            buf.set_res(0, memoryview(e.reshape(-1)))
            evaluate()
            t_w = np.concatenate([t[:1], t[d::d]])
            for a in (t, t_w, e):
                a.setflags(write=False)
            if len(self._grids) >= 4:
                self._grids.pop(next(iter(self._grids)))
            grid = self._grids[k0] = (t, t_w, e)
        return grid

    @property
    def library_path(self) -> Path:
        """The compiled library's file."""
        return self._lib.path

    def prepare_lanes(self, compile: bool = True) -> int:
        """Load the lanes library for the calls that follow (:meth:`LoopLibraries.prepare_lanes`).

        Parameters
        ----------
        compile : bool
            Compile it if no cache has it (3-5 s).

        Returns
        -------
        int
            The lanes the calls of this horizon can use (1: none).
        """
        lanes = self._libraries.prepare_lanes(compile)
        self.compile_time = self._compile_time + self._libraries.compile_time
        return lanes

    def library_for(self, runs: int, threads: int) -> tuple[LoopLibrary, int]:
        """The library and lanes for a call of ``runs`` runs on ``threads`` threads
        (:meth:`LoopLibraries.for_call`).

        Parameters
        ----------
        runs, threads : int

        Returns
        -------
        (LoopLibrary, int)
        """
        choice = self._libraries.for_call(runs, threads)
        self.compile_time = self._compile_time + self._libraries.compile_time
        return choice

    def initial_state(self, x0: np.ndarray, w0: np.ndarray) -> np.ndarray:
        """The loop state of an initial state and weights: :meth:`LoopInputs.initial_state` here.

        Parameters
        ----------
        x0, w0 : ndarray
            As there.

        Returns
        -------
        ndarray (ns,)
        """
        return self._inputs.initial_state(x0, w0)

    def simulate_chunk(self, problems: Sequence[Problem], threads: int, k0: int = 0,
                       noise: np.ndarray | None = None,
                       library: tuple[LoopLibrary, int] | None = None) -> Chunk:
        """One C call (the GIL released) for ``problems``, into pooled output buffers (fresh
        memory costs a page fault per 4 KiB); give them back with :meth:`release`.

        Parameters
        ----------
        problems : sequence of Problem
            Of this structure.
        threads : int
            C threads.
        k0 : int
            First sample (see :meth:`run`).
        noise : ndarray (runs, N + 1, nx), optional
            For a noisy :attr:`loop`.
        library : (LoopLibrary, int), optional
            The library and lanes to use (default: :meth:`library_for` this call).

        Returns
        -------
        Chunk
        """
        start = time.perf_counter()
        d, n = self.block_length, len(problems)
        s0, P = self._inputs.of(problems)
        buffers = self._pool.take(n)
        s_blocks, y = buffers[0][:n], buffers[1][:n]
        bounds = np.array([p.divergence_bound for p in problems], dtype=float)
        library, lanes = library or self.library_for(n, threads)
        scan, threads_used = library(s0, P, self.grid(k0)[2], d, s_blocks, y, threads,
                                     self._inputs.noise(noise, n), self.problem.plant.nx, bounds, lanes)
        return Chunk(buffers, scan, threads_used, time.perf_counter() - start)

    def release(self, chunk: Chunk, keep: int = POOL_SIZE) -> None:
        """Offer a chunk's output buffers back to the pool (reused once no result refers to them).

        Parameters
        ----------
        chunk : Chunk
        keep : int
            Buffer sets the pool keeps (:meth:`~nnbs.sim.fast.library.BufferPool.give`).
        """
        self._pool.give(chunk.buffers, keep)

    @property
    def bytes_per_run(self) -> int:
        """Bytes of output buffers of one run (its weight snapshots and outputs)."""
        N = self.problem.samples
        return 8 * ((N + 1) * self._ny + (N // self.block_length + 1) * self._ns)

    def run(self, problem: Problem | None = None, k0: int = 0,
            noise: np.ndarray | None = None) -> SimulationResult:
        """Simulate one problem of this structure.

        Parameters
        ----------
        problem : Problem, optional
            Default ``problem``; it must have this structure, e.g. from
            :meth:`~nnbs.problem.Problem.with_parameters` or ``dataclasses.replace(problem,
            x0=..., w0=...)``.
        k0 : int
            First sample: the time grid is ``t_k = (k0 + k) Ts``, ``k = 0..N`` (``x0``, ``w0``
            are the state at ``t_{k0}``; a run of N samples from ``k0`` continues one that ended
            there, bit for bit).
        noise : ndarray (N + 1, nx), optional
            The measurement noise of a noisy :attr:`loop`.

        Returns
        -------
        SimulationResult
            As :func:`~nnbs.sim.sampled.simulate_sampled` gives (views of pooled buffers).
        """
        k0 = int(k0)
        if k0 < 0:
            raise ValueError(f"k0 = {k0}: must be >= 0 (first sample index)")
        noise = None if noise is None else np.asarray(noise, dtype=float)[None]
        problems = [self.problem if problem is None else problem]
        chunk = self.simulate_chunk(problems, 1, k0, noise=noise)
        try:
            return chunk_results(self, problems, chunk, k0)[0]
        finally:
            self.release(chunk)

    def run_metrics(self, s0: np.ndarray, P: np.ndarray, noise: np.ndarray | None = None,
                    threads: int = 1, window_start: float = 2.0) -> np.ndarray:
        """Metrics-only runs: one C call on ``threads`` threads (one per window of a noise
        stream), no trajectory kept.

        Parameters
        ----------
        s0 : array_like (runs, ns)
            Initial loop states (see :meth:`initial_state`).
        P : array_like (runs, np + ng [+ nu])
            Plant parameters, controller gains and (a lag) its time constants per run
            (:func:`~nnbs.sim.sampled.loop_parameters`).
        noise : ndarray (runs, N + 1, nx) or NoiseStream, optional
            For a noisy :attr:`loop`: its tables, or a stream of them, drawn a window of samples
            at a time for the runs still going (one C call per window; the same metrics).
        threads : int
        window_start : float
            Start of the RMSE and max-error window, s.

        Returns
        -------
        ndarray (runs, nm)
            Float64, columns :data:`METRIC_FIELDS`; they equal what
            :meth:`~nnbs.sim.results.SimulationResult.metrics` gives for a full run.
        """
        ref = self.problem
        s0, P = np.ascontiguousarray(s0, dtype=float), np.ascontiguousarray(P, dtype=float)
        n_p = self._inputs.n_parameters
        if s0.ndim != 2 or s0.shape[1] != self._ns or P.shape != (len(s0), n_p):
            raise ValueError(f"s0 {s0.shape}, P {P.shape}: must be (runs, {self._ns}) and (runs, {n_p}): "
                             "the plant's parameters, the gains, the lag's time constants "
                             "(nnbs.sim.sampled.loop_parameters)")
        t, _, e = self.grid(0)
        layout, floor_columns = metrics_layout(ref, t, window_start)
        g_min = np.ascontiguousarray(P[:, floor_columns])
        out = np.empty((len(s0), metric_columns(ref)))
        if not len(s0):
            return out
        library, lanes = self.library_for(len(s0), threads)

        def call(table: np.ndarray | None, window: Window | None = None) -> ThreadStats:
            return library.metrics(s0, P, e, table, self._ny, self.block_length, layout, g_min,
                                   ref.divergence_bound, out, threads, lanes, window)
        noise = self._inputs.noise(noise, len(s0), stream=True)
        if not isinstance(noise, NoiseStream):
            self.metrics_threads = call(noise)
            return out
        window = Window(len(s0), self._ns, library.carry_size(ref.samples, layout))
        self.metrics_threads = sum((call(table, window) for table in window.tables(noise, ref.samples)), ThreadStats())
        return out

    def run_batch(self, problems: Sequence[Problem], threads: int = 1,
                  collect: Callable[[SimulationResult], Any] | None = None) -> list:
        """Run many problems of this structure: :func:`nnbs.sim.fast.batch.run_batch` here.

        Parameters
        ----------
        problems, threads, collect
            As there.

        Returns
        -------
        list
            ``collect(result)`` per problem, in order.
        """
        return run_batch(self, problems, threads, collect)


_HORIZONS: dict[tuple, CompiledHorizon] = {}
_LOCK = threading.Lock()


def compile_horizon(problem: Problem, options: CompileOptions | None = None,
                    loop: LoopModel | None = None) -> CompiledHorizon:
    """The compiled N-sample loop of a problem's structure (its sample Function and ``N``): from
    the in-process cache, else the disk cache, else generated and compiled now. Any problem with
    the same plant, controller, references and ``Ts`` (e.g. other parameter values, ``x0``,
    ``w0``) runs on it without recompiling.

    Parameters
    ----------
    problem : Problem
    options : CompileOptions, optional
    loop : LoopModel, optional
        Sensor and actuator models (default none).

    Returns
    -------
    CompiledHorizon
    """
    options = options or CompileOptions()
    loop = loop or LoopModel()
    with _LOCK:
        key, features, compile_time, library = load_library(problem, options, loop)
        # the lag's time constants are inputs of the library, but each horizon feeds its loop's
        ident = (key, problem.samples, loop.actuator_tau)
        horizon = _HORIZONS.get(ident)
        if horizon is None:
            horizon = CompiledHorizon(problem, key, library, compile_time, features, loop, options)
            _HORIZONS[ident] = horizon
        return horizon


def simulate_fast(problem: Problem, options: CompileOptions | None = None) -> SimulationResult:
    """:func:`~nnbs.sim.sampled.simulate_sampled` through the compiled horizon.

    Parameters
    ----------
    problem : Problem
    options : CompileOptions, optional

    Returns
    -------
    SimulationResult
        The same arrays, bit for bit; ``wall_time`` excludes the compilation on first use.
    """
    return compile_horizon(problem, options).run(problem)
