"""Compiled fast path of the sampled-data closed loop (SPEC 4/6) and a threaded batch API.

One sample of the loop (plant RK4 + controller step, :func:`validation.simulate.sampled_step_function`)
is generated as C by CasADi; a small C driver compiled into the same library runs the N-sample
recursion (the loop :func:`~validation.simulate.horizon_function` expresses as a nested
``mapaccum``) writing every sample's outputs straight into the caller's numpy buffers, and runs
many such runs on a pool of POSIX threads inside one ``ctypes`` call (``ctypes`` releases the GIL).
The sample after the last one is evaluated too, so the last row of the result (the controller
outputs at ``t = T``) comes from C as well. Results are the same
:class:`~validation.simulate.SimulationResult` as :func:`~validation.simulate.simulate_sampled`.

**Cache.** A compiled horizon depends only on the *structure key* of a scenario: its
:meth:`~validation.scenario.Scenario.to_dict` without the numbers that enter at run time (initial
state ``simulation.x0``, initial bias weights ``w0_bias``/``v0_bias``) or only after the run
(``name``, ``description``, ``divergence_bound``, ``continuous``), plus ``Ts``, ``T``, the CasADi
version and the compiler flags. Scenarios that differ only in those numbers share one library.
Libraries are kept in-process and on disk under :attr:`CompileOptions.cache_dir` (default
``$NNBS_CACHE``, else ``~/.cache/nnbs``), written atomically (compile to a temporary name, rename).

**Batch.** :meth:`CompiledHorizon.run_batch` hands chunks of runs to the C driver, which splits
each chunk over ``threads`` POSIX threads (each with its own work arrays); Python then only
slices the output buffers into results (no CasADi call per run). Why not CasADi's
``Function.map(n, "thread")``: measured, with full trajectories its single-threaded output
conversion (``DM`` -> numpy, ~40 MB per run) dominated and 2 threads gave 1.0x; and CasADi's
nested ``mapaccum`` C copies the 168-entry state and the outputs at every level of nesting
(about 4000 instructions per sample, more than the sample itself).
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import casadi as ca
import numpy as np

from codegen.files import write_json_atomic
from .problem import Problem, build_problem, initial_weights
from .scenario import Scenario
from .simulate import (SimulationResult, _mark_divergence, block_length, sampled_step_function)

__all__ = ["CompileOptions", "CompiledHorizon", "structure_key", "compile_horizon",
           "simulate_fast", "simulate_batch"]

#: Bumped whenever the generated library's interface changes (invalidates the disk cache).
CACHE_FORMAT = 2
#: Name of the generated one-sample C function (CasADi names its entry points after it) and of
#: the C file (CasADi prefixes the file-level helpers, e.g. ``nnbs_horizon_casadi_int_size``).
ENTRY = "nnbs_sample"
SOURCE = "nnbs_horizon"
#: Bytes of output buffers per batch chunk (runs go to C in chunks this size: small enough that
#: the allocator reuses the buffers instead of page-faulting fresh ones in every chunk).
CHUNK_BYTES = 16 << 20

#: The C driver appended to CasADi's code of the sample function ``nnbs_sample(s, t) -> (s_next,
#: y)``. ``nnbs_fast_batch`` runs ``runs`` horizons of ``N`` samples from the initial states
#: ``s0`` (runs x ns) on the time grid ``t`` (N + 1) on ``threads`` threads: run i writes ``y`` (ny x (N + 1), column k = sample
#: k, column N = the outputs at ``t_N`` with the final state) to ``y + i (N + 1) ny`` and the
#: state at the end of every block of ``d`` samples to ``s_blocks + i (N / d) ns``.
DRIVER = r"""
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
  int runs, threads, index, N, d, ns, ny, status;
  const casadi_real *s0, *t;
  casadi_real *s_blocks, *y;
} nnbs_fast_job;

static int nnbs_fast_run(const nnbs_fast_job *job, int i, const casadi_real **arg, casadi_real **res,
                         casadi_int *iw, casadi_real *w, casadi_real *s) {
  const int N = job->N, d = job->d, ns = job->ns, ny = job->ny;
  casadi_real *cur = s, *next = s + ns, *swap, *y = job->y + (size_t)i * (size_t)(N + 1) * ny;
  casadi_real *blocks = job->s_blocks + (size_t)i * (size_t)(N / d) * ns;
  int k;
  memcpy(cur, job->s0 + (size_t)i * ns, sizeof(casadi_real) * ns);
  for (k = 0; k < N; ++k) {
    arg[0] = cur; arg[1] = job->t + k; res[0] = next; res[1] = y + (size_t)k * ny;
    if (ENTRY(arg, res, iw, w, 0)) return 1;
    swap = cur; cur = next; next = swap;
    if ((k + 1) % d == 0) memcpy(blocks + (size_t)((k + 1) / d - 1) * ns, cur, sizeof(casadi_real) * ns);
  }
  arg[0] = cur; arg[1] = job->t + N; res[0] = 0; res[1] = y + (size_t)N * ny;
  return ENTRY(arg, res, iw, w, 0);
}

static void *nnbs_fast_worker(void *p) {
  nnbs_fast_job *job = (nnbs_fast_job *)((void **)p)[0];
  int tid = (int)(size_t)((void **)p)[1], i, status = 0;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  const casadi_real **arg; casadi_real **res, *w, *s; casadi_int *iw;
  ENTRY_WORK(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = malloc(sizeof(*arg) * (sz_arg + 1)); res = malloc(sizeof(*res) * (sz_res + 1));
  iw = malloc(sizeof(*iw) * (sz_iw + 1)); w = malloc(sizeof(*w) * (sz_w + 2 * job->ns));
  if (!arg || !res || !iw || !w) status = 2;
  s = w ? w + sz_w : 0;
  for (i = tid; !status && i < job->runs; i += job->threads) status = nnbs_fast_run(job, i, arg, res, iw, w, s);
  free((void *)arg); free(res); free(iw); free(w);
  if (status) job->status = status;
  return 0;
}

int nnbs_fast_batch(int runs, int threads, const casadi_real *s0, const casadi_real *t, int N, int d,
                    int ns, int ny, casadi_real *s_blocks, casadi_real *y) {
  nnbs_fast_job job;
  pthread_t pool[64];
  void *ctx[64][2];
  int k, started = 0;
  job.runs = runs; job.N = N; job.d = d; job.ns = ns; job.ny = ny; job.status = 0;
  job.s0 = s0; job.t = t; job.s_blocks = s_blocks; job.y = y;
  if (threads < 1) threads = 1;
  if (threads > 64) threads = 64;
  if (threads > runs) threads = runs > 0 ? runs : 1;
  job.threads = threads;
  for (k = 0; k < threads; ++k) { ctx[k][0] = &job; ctx[k][1] = (void *)(size_t)k; }
  for (k = 1; k < threads; ++k) {
    if (pthread_create(&pool[k], 0, nnbs_fast_worker, ctx[k]) == 0) ++started;
    else { job.status = 3; break; }
  }
  nnbs_fast_worker(ctx[0]);
  for (k = 1; k <= started; ++k) pthread_join(pool[k], 0);
  return job.status;
}
"""


def _default_cache_dir() -> Path:
    return Path(os.environ.get("NNBS_CACHE") or Path.home() / ".cache" / "nnbs")


@dataclass(frozen=True)
class CompileOptions:
    """How the horizon is compiled. ``compiler``: C compiler (default ``$CC``, else ``gcc``);
    ``flags``: optimisation flags (``-shared -fPIC`` and ``-lm`` are always added);
    ``cache_dir``: folder of the compiled libraries (default ``$NNBS_CACHE`` or ``~/.cache/nnbs``)."""

    compiler: str = field(default_factory=lambda: os.environ.get("CC", "gcc"))
    flags: tuple[str, ...] = ("-O2",)
    cache_dir: Path = field(default_factory=_default_cache_dir)

    def __post_init__(self) -> None:
        object.__setattr__(self, "flags", tuple(self.flags))
        object.__setattr__(self, "cache_dir", Path(self.cache_dir))
        if shutil.which(self.compiler) is None:
            raise ValueError(f"CompileOptions.compiler = {self.compiler!r}: not found on PATH")


#: Scenario fields that are run-time inputs or post-processing only (not part of the key).
_RUNTIME_SIMULATION = ("x0", "divergence_bound", "continuous")
_RUNTIME_CHANNEL = ("w0_bias", "v0_bias")


def structure_key(scenario: Scenario, options: CompileOptions) -> str:
    """Hex SHA-256 of everything the compiled horizon depends on (see the module docstring)."""
    data = scenario.to_dict()
    for name in ("name", "description"):
        data.pop(name)
    for name in _RUNTIME_SIMULATION:
        data["simulation"].pop(name)
    for channel in data["channel"]:
        for name in _RUNTIME_CHANNEL:
            channel.pop(name)
    data["key"] = {"Ts": scenario.simulation.Ts, "T": scenario.simulation.T, "format": CACHE_FORMAT,
                   "casadi": ca.__version__, "compiler": options.compiler, "flags": list(options.flags)}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


_Int = ctypes.c_longlong  # casadi_int of the generated code (checked against *_casadi_int_size)
_RealPtr = ctypes.POINTER(ctypes.c_double)


class _Library:
    """``ctypes`` binding of one compiled horizon library (``nnbs_fast_batch`` of :data:`DRIVER`)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._lib = lib = ctypes.CDLL(str(path))
        int_size = getattr(lib, f"{SOURCE}_casadi_int_size")
        int_size.argtypes, int_size.restype = [], ctypes.c_int
        if int_size() != ctypes.sizeof(_Int):
            raise RuntimeError(f"{path}: casadi_int is {int_size()} bytes, expected {ctypes.sizeof(_Int)}")
        self._batch = lib.nnbs_fast_batch
        c_int = ctypes.c_int
        self._batch.argtypes = [c_int, c_int, _RealPtr, _RealPtr, c_int, c_int, c_int, c_int,
                                _RealPtr, _RealPtr]
        self._batch.restype = c_int

    def __call__(self, s0: np.ndarray, t: np.ndarray, d: int, s_blocks: np.ndarray, y: np.ndarray,
                 threads: int) -> None:
        """Run ``len(s0)`` horizons of ``len(t) - 1`` samples (C-contiguous float64 buffers
        ``s0`` (runs, ns), ``s_blocks`` (runs, N/d, ns), ``y`` (runs, N + 1, ny)) on ``threads``
        threads; the GIL is released during the call."""
        runs, ns = s0.shape
        ptr = lambda a: a.ctypes.data_as(_RealPtr)
        status = self._batch(runs, threads, ptr(s0), ptr(t), len(t) - 1, d, ns, y.shape[2],
                             ptr(s_blocks), ptr(y))
        if status:
            raise RuntimeError(f"{self.path}: nnbs_fast_batch() returned {status}")


def _compile(problem: Problem, options: CompileOptions, so_path: Path) -> None:
    """Generate the sample C code of ``problem`` plus :data:`DRIVER` and compile it to
    ``so_path`` atomically."""
    sample = sampled_step_function(problem)
    args = [ca.SX.sym(sample.name_in(k), sample.sparsity_in(k)) for k in range(sample.n_in())]
    sample = ca.Function(ENTRY, args, sample.call(args), {"cse": True})  # a fixed C entry name
    so_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=so_path.parent, prefix=".build-") as tmp:
        source = Path(tmp) / f"{SOURCE}.c"
        gen = ca.CodeGenerator(source.name, {"with_header": False})
        gen.add(sample)
        gen.generate(str(Path(tmp)) + os.sep)
        driver = DRIVER.replace("ENTRY_WORK", f"{ENTRY}_work").replace("ENTRY", ENTRY)
        source.write_text(source.read_text() + driver)
        target = Path(tmp) / so_path.name
        cmd = [options.compiler, *options.flags, "-shared", "-fPIC", "-pthread", "-o", str(target),
               str(source), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode:
            raise RuntimeError(f"compiling the fast path failed ({' '.join(cmd)}):\n{proc.stderr[-2000:]}")
        os.replace(target, so_path)


class CompiledHorizon:
    """The compiled N-sample loop of one scenario structure (see :func:`compile_horizon`).

    ``problem``: the problem it was built for (its ``x0``, ``w0`` are the defaults of
    :meth:`run`); ``key``: structure key; ``compile_time``: seconds spent generating and
    compiling in this process (0.0 when loaded from the cache); ``block_length``: samples per
    weight snapshot."""

    def __init__(self, problem: Problem, key: str, library: _Library, compile_time: float) -> None:
        self.problem = problem
        self.key = key
        self.compile_time = compile_time
        self._lib = library
        N = problem.samples
        self.block_length = d = block_length(N)
        self._t = np.ascontiguousarray(np.arange(N + 1) * problem.Ts)
        self._t.setflags(write=False)
        self._t_w = np.concatenate([[0.0], self._t[d:N + 1:d]])
        self._ns = problem.plant.nx + problem.controller.layout.nw
        self._ny = _output_rows(problem)

    @property
    def library_path(self) -> Path:
        return self._lib.path

    def for_scenario(self, scenario: Scenario) -> Problem:
        """The problem of ``scenario`` (same structure key) sharing this horizon's symbolic objects."""
        sim = scenario.simulation
        return replace(self.problem, name=scenario.name, x0=np.asarray(sim.x0, dtype=float),
                       w0=initial_weights(scenario, self.problem.controller),
                       divergence_bound=sim.divergence_bound, continuous=sim.continuous)

    def _initial_states(self, problems: Sequence[Problem]) -> np.ndarray:
        s0 = np.empty((len(problems), self._ns))
        for i, p in enumerate(problems):
            x0, w0 = np.asarray(p.x0, dtype=float).ravel(), np.asarray(p.w0, dtype=float).ravel()
            if x0.size + w0.size != self._ns:
                raise ValueError(f"x0 and w0 have {x0.size + w0.size} entries together, the horizon "
                                 f"needs {self._ns}")
            s0[i, :x0.size], s0[i, x0.size:] = x0, w0
        return s0

    def _run_chunk(self, problems: Sequence[Problem], threads: int) -> list[SimulationResult]:
        """One C call for ``problems``, then the results (views of the output buffers)."""
        start = time.perf_counter()
        N, d = self.problem.samples, self.block_length
        s0 = self._initial_states(problems)
        s_blocks = np.empty((len(problems), N // d, self._ns))
        y = np.empty((len(problems), N + 1, self._ny))
        self._lib(s0, self._t, d, s_blocks, y, threads)
        per_run = (time.perf_counter() - start) / max(1, len(problems))
        results = []
        for i, p in enumerate(problems):
            result = self._result(p, s_blocks[i], y[i])
            result.wall_time = per_run
            results.append(result)
        return results

    def _result(self, problem: Problem, s_blocks: np.ndarray, y: np.ndarray) -> SimulationResult:
        """What :func:`~validation.simulate.sampled_result` assembles, from the C buffers:
        ``s_blocks`` (N/d, ns) block-end states, ``y`` (N + 1, ny) outputs incl. ``t = T``."""
        nx, c = problem.plant.nx, problem.controller
        sizes = {"x": nx, "r": c.nr, "u": c.nu, "Uz": c.nu, "z": c.nsteps, "G_hat": c.nsteps}
        cols, start = {}, 0
        for name, size in sizes.items():
            cols[name] = y[:, start:start + size]
            start += size
        w = np.empty((s_blocks.shape[0] + 1, c.layout.nw))
        w[0], w[1:] = problem.w0, s_blocks[:, nx:]
        result = SimulationResult(problem, "sampled", self._t, t_w=self._t_w, w=w, Ts=problem.Ts, **cols)
        _mark_divergence(result)
        return result

    def run(self, problem: Problem | None = None) -> SimulationResult:
        """Simulate ``problem`` (default: :attr:`problem`; it must have this structure, e.g. from
        :meth:`for_scenario` or ``dataclasses.replace(problem, x0=..., w0=...)``)."""
        return self._run_chunk([self.problem if problem is None else problem], 1)[0]

    def run_batch(self, problems: Sequence[Problem], threads: int = 1,
                  collect: Callable[[SimulationResult], Any] | None = None) -> list:
        """Run every problem of ``problems`` (same structure) on ``threads`` threads; returns
        ``collect(result)`` per problem in order (default: the results themselves). Runs go to C
        in chunks of at most :data:`CHUNK_BYTES` of output; a reducing ``collect`` (e.g.
        ``lambda r: r.metrics()``) keeps memory at one chunk of trajectories."""
        if threads < 1:
            raise ValueError(f"threads = {threads}: must be >= 1")
        collect = collect or (lambda result: result)
        N = self.problem.samples
        per_run = 8 * ((N + 1) * self._ny + (N // self.block_length) * self._ns)
        chunk = max(threads, CHUNK_BYTES // per_run)
        out: list = []
        for k in range(0, len(problems), chunk):
            out.extend(collect(r) for r in self._run_chunk(problems[k:k + chunk], threads))
        return out


def _output_rows(problem: Problem) -> int:
    """Rows of the stacked per-sample output ``[x; r; u; Uz; z; G_hat]``."""
    c = problem.controller
    return problem.plant.nx + c.nr + 2 * c.nu + 2 * c.nsteps


_MEMORY: dict[str, CompiledHorizon] = {}
_LOCK = threading.Lock()


def compile_horizon(scenario: Scenario, options: CompileOptions | None = None) -> CompiledHorizon:
    """The compiled horizon of ``scenario``'s structure: from the in-process cache, else the disk
    cache, else generated and compiled now (about 1-2 s with gcc -O2)."""
    options = options or CompileOptions()
    key = structure_key(scenario, options)
    with _LOCK:
        cached = _MEMORY.get(key)
        if cached is not None:
            return cached
        problem = build_problem(scenario)
        so_path = options.cache_dir / f"nnbs_fast_{key[:32]}.so"
        compile_time = 0.0
        if not so_path.exists():
            start = time.perf_counter()
            _compile(problem, options, so_path)
            compile_time = time.perf_counter() - start
            write_json_atomic(so_path.with_suffix(".json"),
                              {"key": key, "scenario": scenario.to_dict(), "options":
                               {"compiler": options.compiler, "flags": list(options.flags)}})
        compiled = CompiledHorizon(problem, key, _Library(so_path), compile_time)
        _MEMORY[key] = compiled
        return compiled


def simulate_fast(scenario: Scenario, options: CompileOptions | None = None) -> SimulationResult:
    """:func:`~validation.simulate.simulate_sampled` of ``scenario`` through the compiled horizon
    (compiled on first use; ``wall_time`` excludes compilation)."""
    compiled = compile_horizon(scenario, options)
    return compiled.run(compiled.for_scenario(scenario))


def simulate_batch(scenarios: Sequence[Scenario], threads: int = 1,
                   collect: Callable[[SimulationResult], Any] | None = None,
                   options: CompileOptions | None = None) -> list:
    """Run many scenarios; those with the same :func:`structure_key` (differing only in
    ``x0``, initial bias weights, name, divergence bound) share one compiled library and run on
    ``threads`` threads. Returns ``collect(result)`` per scenario, in order."""
    groups: dict[str, list[int]] = {}
    compiled: dict[str, CompiledHorizon] = {}
    for i, sc in enumerate(scenarios):
        horizon = compile_horizon(sc, options)
        compiled[horizon.key] = horizon
        groups.setdefault(horizon.key, []).append(i)
    out: list = [None] * len(scenarios)
    for key, indices in groups.items():
        horizon = compiled[key]
        problems = [horizon.for_scenario(scenarios[i]) for i in indices]
        for i, value in zip(indices, horizon.run_batch(problems, threads, collect)):
            out[i] = value
    return out
