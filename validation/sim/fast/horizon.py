"""Compiled fast path of the sampled-data closed loop (README, Deviations) and a threaded batch API.

One sample of the loop (plant RK4 + controller step, :func:`nnbs.sim.sampled.sampled_step_function`)
is generated as C by CasADi, with its time-only parts (references, disturbances: sin/cos of
``t``) split off by ``casadi.extract_parametric`` into a *feature* Function of ``t`` that is
evaluated once per time grid (by CasADi, vectorised over the samples) and shared by every run of a
batch; the C sample function reads the features of its sample instead of ``t`` (the same
operations on the same numbers: results are bit for bit those of the CasADi virtual machine).
CasADi's null-pointer tests are dropped from the C (the driver passes every buffer). A small C driver compiled into the same library runs the N-sample
recursion (the loop :func:`~nnbs.sim.sampled.horizon_function` expresses as a nested
``mapaccum``) writing every sample's outputs straight into the caller's numpy buffers, and runs
many such runs on a pool of POSIX threads inside one ``ctypes`` call (``ctypes`` releases the GIL).
The sample after the last one is evaluated too, so the last row of the result (the controller
outputs at ``t = T``) comes from C as well. Results are the same
:class:`~nnbs.sim.results.SimulationResult` as :func:`~nnbs.sim.sampled.simulate_sampled`.

**Cache** (:mod:`nnbs.sim.fast.cache`). A compiled library depends only on the CasADi sample
function: problems that differ only in parameter values, ``x0``, ``w0``, ``T``, ``name`` or
``divergence_bound`` share one library, kept in-process and on disk.

**Batch.** :meth:`CompiledHorizon.run_batch` hands chunks of runs to the C driver, whose
``threads`` POSIX threads (each with its own work arrays) take one run after another; while it
writes a run's outputs the driver also flags the runs that hold a non-finite value or a state
beyond their bound, so Python only slices the output buffers into results (views, no copies; no
CasADi call and no pass over the trajectories per run) and scans only the flagged runs. Output buffers are pooled per horizon and reused once no result
refers to them (:class:`~nnbs.sim.fast.library.BufferPool`). CasADi's ``Function.map(n, "thread")`` is not used: with
full trajectories its single-threaded output conversion (``DM`` -> numpy) dominates, and its
nested ``mapaccum`` C copies the state and the outputs at every level of nesting (README,
"Performance", has the measurements).

**Metrics only** (:mod:`nnbs.sim.fast.metrics`). :meth:`CompiledHorizon.run_metrics` runs the
same loop through a second C entry point that keeps no trajectory: per run it computes on the fly what
:meth:`~nnbs.sim.results.SimulationResult.metrics` computes from a full run (divergence
sample, RMSE with numpy's pairwise summation, max error, peak ``|u|``, G^-on-floor share), equal
bit for bit (tested). **Sensor and actuator models** (:class:`~nnbs.sim.loop.LoopModel`:
noise, delay, saturation) are compiled into the sample function; the noise of each run is a
per-sample input table made by the caller (README "Robustness").
"""
from __future__ import annotations

import platform
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import casadi as ca
import numpy as np

from nnbs.codegen.lanes import LanesUnsupported
from nnbs.problem import Problem
from nnbs.sim.loop import LoopModel
from nnbs.sim.results import SimulationResult, mark_divergence, output_rows, split_outputs
from nnbs.sim.sampled import block_length

from .cache import COMPILE_COUNT, CompileOptions, library_key, load_library, sample_parts
from .library import BufferPool, LoopLibrary, ThreadStats
from .metrics import FAILURES, METRIC_FIELDS, metric_columns, metrics_layout

__all__ = ["CompileOptions", "CompiledHorizon", "library_key", "compile_horizon",
           "simulate_fast", "simulate_batch", "sample_parts", "COMPILE_COUNT", "METRIC_FIELDS",
           "FAILURES"]

#: Samples (runs x (N + 1)) of one call from which the lanes library is worth compiling (3-5 s)
#: when no cache has it: at about 0.4 us saved per sample, a second or more on two threads.
LANES_COMPILE_SAMPLES = 10_000_000
#: Bytes of output buffers per batch chunk (runs go to C in chunks this size: small enough that
#: the allocator reuses the buffers instead of page-faulting fresh ones in every chunk).
CHUNK_BYTES = 16 << 20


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
        self.compile_time = compile_time
        self.options = options or CompileOptions()
        self._lib = library
        self._lanes_lib: LoopLibrary | None | bool = False       # False: not loaded yet; None: none
        self._features = features
        self._features_map: ca.Function | None = None
        self.block_length = block_length(problem.samples)
        self._grids: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._ns = problem.plant.nx * (1 + self.loop.delay_samples) + problem.controller.layout.nw
        self._ny = output_rows(problem)
        #: Of the last :meth:`run_batch`: ``c_s`` seconds in the C calls (summed over chunks),
        #: ``python_s`` seconds assembling and collecting results, ``wall_s``, ``cpu_s``
        #: (process CPU time, all threads), ``chunks``, and from the C pool's own counters
        #: ``c_thread_cpu_s`` (CPU seconds of each C thread) and ``c_thread_runs``.
        self.batch_stats: dict[str, Any] = {}
        #: What the C threads of the last :meth:`run_metrics` did (the pool's own counters).
        self.metrics_threads = ThreadStats()
        N, d = problem.samples, self.block_length
        self._pool = BufferPool(((N // d + 1, self._ns), (N + 1, self._ny)))   # of earlier runs

    def _grid(self, k0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, t_w, e)`` of the run starting at sample ``k0``: sample times ``(k0 + k) Ts``
        (N + 1), weight-snapshot times (N/d + 1) and time features (N + 1, ne), read-only; the
        last few grids are kept."""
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
        """Load the lanes library (:attr:`CompileOptions.lanes` runs at once per thread), from a
        cache or, with ``compile``, compiled now (3-5 s), for the calls that follow.

        Parameters
        ----------
        compile : bool
            Compile it if no cache has it.

        Returns
        -------
        int
            The lanes the calls of this horizon can use (1: none, e.g. no AVX2, an operation
            without a lane form, lanes = 1, or not compiled).
        """
        lanes = self.options.lanes
        if lanes < 2 or platform.machine().lower() not in ("x86_64", "amd64"):
            return 1
        if self._lanes_lib is False:
            try:
                *_, compile_time, library = load_library(self.problem, self.options, self.loop, lanes, not compile)
            except LanesUnsupported:
                library, compile_time = None, 0.0
            if library is None and not compile:
                return 1                                 # not compiled: ask again next time
            self._lanes_lib = library if library is not None and library.lanes > 1 else None
            self.compile_time += compile_time
        return lanes if self._lanes_lib else 1

    def _library(self, runs: int, threads: int) -> tuple[LoopLibrary, int]:
        """The library and lanes for a call of ``runs`` runs on ``threads`` threads: the lanes
        library when every thread gets ``options.lanes`` runs at least and the processor runs it
        (compiled for a call of :data:`LANES_COMPILE_SAMPLES` samples or more, else only if a
        cache has it, see :meth:`prepare_lanes`), else this one, one run at a time."""
        if runs < self.options.lanes * threads:
            return self._lib, 1
        lanes = self.prepare_lanes(compile=runs * (self.problem.samples + 1) >= LANES_COMPILE_SAMPLES)
        return (self._lanes_lib, lanes) if lanes > 1 else (self._lib, 1)

    def _initial_states(self, problems: Sequence[Problem]) -> tuple[np.ndarray, np.ndarray]:
        """``(s0 (runs, ns), p (runs, np))`` of ``problems``, which must fit this horizon (with a
        measurement delay the remembered states start at ``x0``)."""
        ref = self.problem
        s0 = np.empty((len(problems), self._ns))
        P = np.empty((len(problems), ref.plant.np))
        names: dict[tuple[int, int], tuple[str, ...]] = {}   # per plant and controller: checked once
        for i, p in enumerate(problems):
            structure = (id(p.plant), id(p.controller))
            if structure not in names:
                if (p.plant.nx, p.controller.layout.nw, p.plant.np) != \
                        (ref.plant.nx, ref.controller.layout.nw, ref.plant.np):
                    self._misfit(p)
                names[structure] = p.plant.parameter_names
            if (p.samples, p.Ts) != (ref.samples, ref.Ts):
                self._misfit(p)
            s0[i] = self.initial_state(p.x0, p.w0)
            parameters = p.parameters
            P[i] = [parameters[n] for n in names[structure]]
        return s0, P

    def _misfit(self, problem: Problem) -> None:
        """Raise the error of a problem that does not fit this horizon."""
        ref = self.problem
        raise ValueError(f"problem {problem.name!r} does not fit this compiled horizon (N = "
                         f"{ref.samples}, Ts = {ref.Ts:g} s, nx = {ref.plant.nx}, nw = "
                         f"{ref.controller.layout.nw}, np = {ref.plant.np}): use compile_horizon(problem)")

    def initial_state(self, x0: np.ndarray, w0: np.ndarray) -> np.ndarray:
        """The loop state of an initial state and weights (with a measurement delay the
        remembered states start at ``x0``).

        Parameters
        ----------
        x0 : ndarray (nx,)
        w0 : ndarray (nw,)

        Returns
        -------
        ndarray (ns,)
        """
        return np.concatenate([x0, w0] + [x0] * self.loop.delay_samples)

    def _check_noise(self, noise: np.ndarray | None, runs: int) -> np.ndarray | None:
        """``noise`` as (runs, N + 1, nx) C-contiguous, checked against :attr:`loop`."""
        if not self.loop.noisy:
            if noise is not None:
                raise ValueError("this horizon has no measurement noise input (LoopModel.noise_std)")
            return None
        shape = (runs, self.problem.samples + 1, self.problem.plant.nx)
        if noise is None or np.shape(noise) != shape:
            raise ValueError(f"noise: a noisy loop needs a noise table of shape {shape}, got "
                             f"{None if noise is None else np.shape(noise)}")
        return np.ascontiguousarray(noise, dtype=float)

    def _run_chunk(self, problems: Sequence[Problem], threads: int, k0: int = 0,
                   noise: np.ndarray | None = None) -> list[SimulationResult]:
        """One C call for ``problems``, then the results (views of the output buffers)."""
        chunk = self._simulate_chunk(problems, threads, k0, noise=noise)
        try:
            return self._results(problems, chunk, k0)
        finally:
            self._pool.give(chunk.buffers)

    def _simulate_chunk(self, problems: Sequence[Problem], threads: int, k0: int,
                        noise: np.ndarray | None = None,
                        library: tuple[LoopLibrary, int] | None = None) -> "_Chunk":
        """The C part of a chunk (releases the GIL), into pooled output buffers (fresh memory
        costs a page fault per 4 KiB, see the module docstring); ``library``: the library and
        lanes to use (default: :meth:`_library` of this chunk)."""
        start = time.perf_counter()
        d, n = self.block_length, len(problems)
        s0, P = self._initial_states(problems)
        buffers = self._pool.take(n)
        s_blocks, y = buffers[0][:n], buffers[1][:n]
        bounds = np.array([p.divergence_bound for p in problems], dtype=float)
        library, lanes = library or self._library(n, threads)
        scan, threads_used = library(s0, P, self._grid(k0)[2], d, s_blocks, y, threads,
                                     self._check_noise(noise, n), self.problem.plant.nx, bounds, lanes)
        return _Chunk(buffers, scan, threads_used, time.perf_counter() - start)

    def _results(self, problems: Sequence[Problem], chunk: "_Chunk", k0: int) -> list[SimulationResult]:
        """The results of a chunk from its C buffers (views, no copies):
        :func:`~nnbs.sim.results.mark_divergence` only for the runs the C driver flagged."""
        n = len(problems)
        s_blocks, y = chunk.buffers[0][:n], chunk.buffers[1][:n]
        per_run = chunk.seconds / max(1, n)
        results = []
        for i, p in enumerate(problems):
            result = self._result(p, s_blocks[i], y[i], k0, scan=bool(chunk.scan[i]))
            result.wall_time = per_run
            results.append(result)
        return results

    def _result(self, problem: Problem, s_blocks: np.ndarray, y: np.ndarray, k0: int = 0,
                scan: bool = True) -> SimulationResult:
        """What :func:`~nnbs.sim.sampled.sampled_result` assembles, from the C buffers (views,
        no copies): ``s_blocks`` (N/d + 1, ns) initial and block-end states, ``y`` (N + 1, ny)
        outputs incl. ``t = T``;
        ``scan``: look for divergence (False when the caller has checked the whole chunk)."""
        t, t_w, _ = self._grid(k0)
        cols = split_outputs(problem, y)
        nx, nw = problem.plant.nx, problem.controller.layout.nw
        result = SimulationResult(problem, "sampled", t, t_w=t_w, w=s_blocks[:, nx:nx + nw], Ts=problem.Ts, **cols)
        if scan:
            mark_divergence(result)
        return result

    def run(self, problem: Problem | None = None, k0: int = 0,
            noise: np.ndarray | None = None) -> SimulationResult:
        """Simulate one problem of this structure.

        Parameters
        ----------
        problem : Problem, optional
            Default :attr:`problem`; it must have this structure, e.g. from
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
        return self._run_chunk([self.problem if problem is None else problem], 1, k0, noise)[0]

    def run_metrics(self, s0: np.ndarray, P: np.ndarray, noise: np.ndarray | None = None,
                    threads: int = 1, window_start: float = 2.0) -> np.ndarray:
        """Metrics-only runs: one C call on ``threads`` threads, no trajectory kept.

        Parameters
        ----------
        s0 : array_like (runs, ns)
            Initial loop states (see :meth:`initial_state`).
        P : array_like (runs, np)
            Plant parameters.
        noise : ndarray (runs, N + 1, nx), optional
            For a noisy :attr:`loop`.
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
        if s0.ndim != 2 or s0.shape[1] != self._ns or P.shape != (len(s0), ref.plant.np):
            raise ValueError(f"s0 {s0.shape}, P {P.shape}: must be (runs, {self._ns}) and "
                             f"(runs, {ref.plant.np})")
        t, _, e = self._grid(0)
        layout, g_min = metrics_layout(ref, t, window_start)
        out = np.empty((len(s0), metric_columns(ref)))
        if len(s0):
            library, lanes = self._library(len(s0), threads)
            self.metrics_threads = library.metrics(s0, P, e, self._check_noise(noise, len(s0)), self._ny,
                                                   self.block_length, layout, g_min, ref.divergence_bound,
                                                   out, threads, lanes)
        return out

    def run_batch(self, problems: Sequence[Problem], threads: int = 1,
                  collect: Callable[[SimulationResult], Any] | None = None) -> list:
        """Run many problems of this structure. Runs go to C in chunks of at most
        :data:`CHUNK_BYTES` of output (or one run per thread and lane); a reducing ``collect``
        (e.g. ``lambda r: r.metrics()``) keeps memory at one chunk of trajectories.

        Parameters
        ----------
        problems : sequence of Problem
        threads : int
            C threads (>= 1).
        collect : callable, optional
            Applied to each :class:`~nnbs.sim.results.SimulationResult`.

        Returns
        -------
        list
            ``collect(result)`` per problem, in order (default: the results themselves).
        """
        if threads < 1:
            raise ValueError(f"threads = {threads}: must be >= 1")
        start, cpu = time.perf_counter(), time.process_time()
        N = self.problem.samples
        per_run = 8 * ((N + 1) * self._ny + (N // self.block_length + 1) * self._ns)
        library = self._library(len(problems), threads)
        group = threads * library[1]                 # runs the threads take at once
        chunk = max(group, CHUNK_BYTES // per_run // group * group)
        parts = [problems[k:k + chunk] for k in range(0, len(problems), chunk)]
        out: list = []
        c_s = python_s = 0.0
        c_threads = ThreadStats()
        # chunk by chunk: C (GIL released, ``threads`` threads taking one run after another),
        # then Python makes that chunk's results (views; the C driver flagged the runs that
        # need a divergence scan) and collects them. With a reducing ``collect`` the chunk's
        # buffers go back to the pool and are reused; results that are kept keep theirs.
        for part in parts:
            done = self._simulate_chunk(part, threads, 0, library=library)
            c_s += done.seconds
            c_threads += done.threads
            t0 = time.perf_counter()
            results = self._results(part, done, 0)
            out.extend(results if collect is None else [collect(r) for r in results])
            del results
            self._pool.give(done.buffers)
            del done
            python_s += time.perf_counter() - t0
        self.batch_stats = {"c_s": c_s, "python_s": python_s, "chunks": len(parts),
                            "wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu,
                            "c_thread_cpu_s": list(c_threads.cpu_s), "c_thread_runs": list(c_threads.runs)}
        return out


@dataclass
class _Chunk:
    """One C call of :meth:`CompiledHorizon.run_batch`: its output buffers ``[s_blocks, y]``,
    the runs flagged for a divergence scan, what the C threads did, and its wall seconds."""

    buffers: list
    scan: np.ndarray
    threads: ThreadStats
    seconds: float


_HORIZONS: dict[tuple[str, int], CompiledHorizon] = {}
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
        horizon = _HORIZONS.get((key, problem.samples))
        if horizon is None:
            horizon = CompiledHorizon(problem, key, library, compile_time, features, loop, options)
            _HORIZONS[(key, problem.samples)] = horizon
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


def simulate_batch(problems: Sequence[Problem], threads: int = 1,
                   collect: Callable[[SimulationResult], Any] | None = None,
                   options: CompileOptions | None = None) -> list:
    """Run many problems; those with the same structure (see :func:`compile_horizon`: e.g. one
    problem's :meth:`~nnbs.problem.Problem.with_parameters` copies) share one compiled
    library and run on ``threads`` threads.

    Parameters
    ----------
    problems : sequence of Problem
    threads : int
    collect : callable, optional
        Applied to each result (see :meth:`CompiledHorizon.run_batch`).
    options : CompileOptions, optional

    Returns
    -------
    list
        ``collect(result)`` per problem, in order.
    """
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
