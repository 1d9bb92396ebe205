"""Compiled fast path of the sampled-data closed loop (SPEC 4/6) and a threaded batch API.

The N-sample recursion of :func:`validation.simulate.horizon_function` (plant RK4 + controller
step, nested ``mapaccum``) is generated as C by CasADi, compiled once with the system C compiler
into a shared library and called through ``ctypes`` straight into numpy buffers. Results are the
same :class:`~validation.simulate.SimulationResult` as :func:`~validation.simulate.simulate_sampled`.

**Cache.** A compiled horizon depends only on the *structure key* of a scenario: its
:meth:`~validation.scenario.Scenario.to_dict` without the numbers that enter at run time (initial
state ``simulation.x0``, initial bias weights ``w0_bias``/``v0_bias``) or only after the run
(``name``, ``description``, ``divergence_bound``, ``continuous``), plus ``Ts``, ``T``, the CasADi
version and the compiler flags. Scenarios that differ only in those numbers share one library.
Libraries are kept in-process and on disk under :attr:`CompileOptions.cache_dir` (default
``$NNBS_CACHE``, else ``~/.cache/nnbs``), written atomically (compile to a temporary name, rename).

**Batch.** :meth:`CompiledHorizon.run_batch` runs many initial conditions / initial weights on a
pool of threads, each calling the library with its own work arrays (``ctypes`` releases the GIL
during the call). CasADi's ``Function.map(n, "thread")`` was measured and not used: with full
trajectories its single-threaded output conversion (``DM`` -> numpy, ~40 MB per run) dominates
and 2 threads gave 1.0x.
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
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import casadi as ca
import numpy as np

from .files import write_json_atomic
from .problem import Problem, build_problem, initial_weights
from .scenario import Scenario
from .simulate import SimulationResult, block_length, horizon_function, sampled_result

__all__ = ["CompileOptions", "CompiledHorizon", "structure_key", "compile_horizon",
           "simulate_fast", "simulate_batch"]

#: Bumped whenever the generated library's interface changes (invalidates the disk cache).
CACHE_FORMAT = 1
#: Name of the generated C function (CasADi names its entry points after it) and of the C file
#: (CasADi prefixes the file-level helpers, e.g. ``nnbs_horizon_casadi_int_size``, with it).
ENTRY = "horizon"
SOURCE = "nnbs_horizon"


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
    """``ctypes`` binding of one generated horizon library (CasADi's C calling convention)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._lib = lib = ctypes.CDLL(str(path))
        int_size = getattr(lib, f"{SOURCE}_casadi_int_size")
        int_size.argtypes, int_size.restype = [], ctypes.c_int
        if int_size() != ctypes.sizeof(_Int):
            raise RuntimeError(f"{path}: casadi_int is {int_size()} bytes, expected {ctypes.sizeof(_Int)}")
        work = getattr(lib, f"{ENTRY}_work")
        work.argtypes, work.restype = [ctypes.POINTER(_Int)] * 4, ctypes.c_int
        sizes = [_Int() for _ in range(4)]
        work(*[ctypes.byref(s) for s in sizes])
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (int(s.value) for s in sizes)
        self._eval = getattr(lib, ENTRY)
        self._eval.argtypes = [ctypes.POINTER(_RealPtr), ctypes.POINTER(_RealPtr),
                               ctypes.POINTER(_Int), _RealPtr, ctypes.c_int]
        self._eval.restype = ctypes.c_int
        self._checkout = getattr(lib, f"{ENTRY}_checkout")
        self._checkout.argtypes, self._checkout.restype = [], ctypes.c_int
        self._release = getattr(lib, f"{ENTRY}_release")
        self._release.argtypes, self._release.restype = [ctypes.c_int], None
        self._local = threading.local()

    def __call__(self, inputs: Sequence[np.ndarray], outputs: Sequence[np.ndarray]) -> None:
        """Evaluate with C-contiguous float64 ``inputs`` (read) and ``outputs`` (written in place)."""
        local = self._local
        if not hasattr(local, "w"):  # per-thread work arrays
            local.arg = (_RealPtr * max(1, self.sz_arg))()
            local.res = (_RealPtr * max(1, self.sz_res))()
            local.iw = (_Int * max(1, self.sz_iw))()
            local.w = (ctypes.c_double * max(1, self.sz_w))()
        for k, a in enumerate(inputs):
            local.arg[k] = a.ctypes.data_as(_RealPtr)
        for k, a in enumerate(outputs):
            local.res[k] = a.ctypes.data_as(_RealPtr)
        mem = self._checkout()
        try:
            status = self._eval(local.arg, local.res, local.iw, local.w, mem)
        finally:
            self._release(mem)
        if status:
            raise RuntimeError(f"{self.path}: {ENTRY}() returned {status}")


def _compile(problem: Problem, options: CompileOptions, so_path: Path) -> None:
    """Generate the horizon C code of ``problem`` and compile it to ``so_path`` atomically."""
    inner, _ = horizon_function(problem)
    args = [ca.MX.sym(inner.name_in(k), inner.sparsity_in(k)) for k in range(inner.n_in())]
    horizon = ca.Function(ENTRY, args, inner.call(args))  # a fixed C entry name for any N
    so_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=so_path.parent, prefix=".build-") as tmp:
        source = Path(tmp) / f"{SOURCE}.c"
        gen = ca.CodeGenerator(source.name, {"with_header": False})
        gen.add(horizon)
        gen.generate(str(Path(tmp)) + os.sep)
        target = Path(tmp) / so_path.name
        cmd = [options.compiler, *options.flags, "-shared", "-fPIC", "-o", str(target), str(source), "-lm"]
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
        self._t = np.ascontiguousarray(np.arange(N) * problem.Ts)
        self._ns = problem.plant.nx + problem.controller.layout.nw
        self._shapes = ((N // d, self._ns), (N, _output_rows(problem)))

    @property
    def library_path(self) -> Path:
        return self._lib.path

    def for_scenario(self, scenario: Scenario) -> Problem:
        """The problem of ``scenario`` (same structure key) sharing this horizon's symbolic objects."""
        sim = scenario.simulation
        return replace(self.problem, name=scenario.name, x0=np.asarray(sim.x0, dtype=float),
                       w0=initial_weights(scenario, self.problem.controller),
                       divergence_bound=sim.divergence_bound, continuous=sim.continuous)

    def run(self, problem: Problem | None = None) -> SimulationResult:
        """Simulate ``problem`` (default: :attr:`problem`; it must have this structure, e.g. from
        :meth:`for_scenario` or ``dataclasses.replace(problem, x0=..., w0=...)``)."""
        start = time.perf_counter()
        problem = self.problem if problem is None else problem
        s0 = np.ascontiguousarray(np.concatenate([problem.x0, problem.w0]), dtype=float)
        if s0.shape != (self._ns,):
            raise ValueError(f"x0 and w0 have {s0.size} entries together, the horizon needs {self._ns}")
        s_blocks, y = (np.empty(shape) for shape in self._shapes)
        self._lib((s0, self._t), (s_blocks, y))
        result = sampled_result(problem, s_blocks.T, y, self.block_length)
        result.wall_time = time.perf_counter() - start
        return result

    def run_batch(self, problems: Sequence[Problem], threads: int = 1,
                  collect: Callable[[SimulationResult], Any] | None = None) -> list:
        """Run every problem of ``problems`` (same structure) on ``threads`` threads; returns
        ``collect(result)`` per problem in order (default: the results themselves). A reducing
        ``collect`` (e.g. ``lambda r: r.metrics()``) keeps memory at ``threads`` trajectories."""
        if threads < 1:
            raise ValueError(f"threads = {threads}: must be >= 1")
        collect = collect or (lambda result: result)
        if threads == 1:
            return [collect(self.run(p)) for p in problems]
        with ThreadPoolExecutor(max_workers=threads) as pool:
            return list(pool.map(lambda p: collect(self.run(p)), problems))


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
