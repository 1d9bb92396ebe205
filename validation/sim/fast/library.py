"""The ``ctypes`` binding of a compiled loop library (the driver's ``nnbs_fast_batch`` and
``nnbs_fast_metrics``) and the pool of output buffers the runs write into.

Output buffers are pooled per horizon and reused once no result refers to them: fresh memory
costs a page fault per 4 KiB, which can cost as much as the simulation and serialise the threads.
"""
from __future__ import annotations

import ctypes
import sys
import threading
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Iterator

import numpy as np

from nnbs.codegen.native import SharedLibrary
from nnbs.sim.loop import NoiseStream

__all__ = ["LoopLibrary", "Window", "ThreadStats", "Chunk", "BufferPool", "POOL_SIZE"]

#: Output-buffer sets kept per compiled horizon for reuse (see :class:`BufferPool`).
POOL_SIZE = 2

_Int = ctypes.c_longlong  # casadi_int of the generated code (checked against *_casadi_int_size)
_RealPtr = ctypes.POINTER(ctypes.c_double)


def _ptr(a: np.ndarray):
    """``a``'s data as ``double *`` (``a`` must be C-contiguous float64)."""
    if a.dtype != np.float64 or not a.flags.c_contiguous:
        raise ValueError("fast path buffers must be C-contiguous float64")
    return a.ctypes.data_as(_RealPtr)


def _inputs(s0: np.ndarray, p: np.ndarray, noise: np.ndarray | None) -> tuple:
    """``((s0, p, noise) buffers, noise entries per sample)``: a one-entry dummy stands in for an
    empty ``p`` (np = 0) or no noise, so every pointer passed to C is valid."""
    p_buf = p if p.size else np.zeros((len(s0), 1))
    n_buf = noise if noise is not None else np.zeros(1)
    return (s0, p_buf, n_buf), 0 if noise is None else noise.shape[-1]


class LoopLibrary:
    """A compiled loop library loaded through :class:`~nnbs.codegen.native.SharedLibrary`.

    Parameters
    ----------
    path : Path
        The library file.
    source : str
        Name of its C file (CasADi prefixes the file-level helpers with it, e.g.
        ``<source>_casadi_int_size``).
    """

    def __init__(self, path: Path, source: str) -> None:
        self.path = path
        self._lib = lib = SharedLibrary(path)
        int_size = lib.function(f"{source}_casadi_int_size", [], ctypes.c_int)()
        if int_size != ctypes.sizeof(_Int):
            raise RuntimeError(f"{path}: casadi_int is {int_size} bytes, expected {ctypes.sizeof(_Int)}")
        c_int = ctypes.c_int
        common = [c_int, c_int, c_int, _RealPtr, _RealPtr, c_int, _RealPtr, c_int, _RealPtr, c_int, c_int, c_int,
                  c_int, c_int]
        self._batch = lib.function("nnbs_fast_batch", [*common, _RealPtr, _RealPtr, c_int, _RealPtr,
                                                       ctypes.POINTER(c_int), _RealPtr], c_int)
        self._metrics = lib.function("nnbs_fast_metrics", [*common, ctypes.POINTER(c_int), _RealPtr,
                                                           ctypes.c_double, _RealPtr, c_int, c_int, c_int,
                                                           ctypes.POINTER(c_int), _RealPtr, _RealPtr, _RealPtr], c_int)
        self._carry = lib.function("nnbs_fast_carry", [c_int, ctypes.POINTER(c_int)], c_int)
        #: Runs one thread evaluates at once on this processor (1: one at a time).
        self.lanes = lib.function("nnbs_fast_lanes_available", [], c_int)()

    def __call__(self, s0: np.ndarray, p: np.ndarray, e: np.ndarray, d: int, s_blocks: np.ndarray,
                 y: np.ndarray, threads: int, noise: np.ndarray | None, nx: int,
                 bounds: np.ndarray, lanes: int = 1) -> tuple[np.ndarray, ThreadStats]:
        """Run ``len(s0)`` horizons of ``len(e) - 1`` samples on ``threads`` threads (each takes
        the next run when it finishes one, on :attr:`lanes` lanes when ``lanes`` > 1); the GIL is
        released during the call.

        Parameters
        ----------
        s0 : ndarray (runs, ns)
            Initial loop states.
        p : ndarray (runs, np)
            Plant parameters.
        e : ndarray (N + 1, ne)
            Time features, row k = sample k.
        d : int
            Samples per weight snapshot.
        s_blocks : ndarray (runs, N/d + 1, ns)
            Written: the initial state and the state after every block of ``d`` samples.
        y : ndarray (runs, N + 1, ny)
            Written: the outputs of every sample.
        threads : int
        noise : ndarray (runs, N + 1, nx) or None
            Measurement noise of a noisy loop.
        nx : int
            Plant states (the first ``nx`` outputs of a sample).
        bounds : ndarray (runs,)
            Divergence bound of each run.
        lanes : int
            > 1: evaluate :attr:`lanes` runs at once per thread (same results).

        All buffers are C-contiguous float64.

        Returns
        -------
        scan : ndarray of bool (runs,)
            True for a run with a non-finite value in ``y`` or ``s_blocks`` or a state beyond its
            bound: only those need :func:`nnbs.sim.results.mark_divergence`.
        stats : ThreadStats
            What each C thread did.
        """
        (s0, p_buf, n_buf), nn = _inputs(s0, p, noise)
        scan = np.zeros(len(s0), dtype=np.intc)
        stats = ThreadStats.table(threads)
        status = self._batch(len(s0), threads, lanes, _ptr(s0), _ptr(p_buf), p.shape[1], _ptr(e), e.shape[1],
                             _ptr(n_buf), nn, len(e) - 1, d, s0.shape[1], y.shape[2], _ptr(s_blocks), _ptr(y),
                             nx, _ptr(bounds), scan.ctypes.data_as(ctypes.POINTER(ctypes.c_int)), _ptr(stats))
        if status:
            raise RuntimeError(f"{self.path}: nnbs_fast_batch() returned {status}")
        return scan.astype(bool), ThreadStats.of(stats)

    def metrics(self, s0: np.ndarray, p: np.ndarray, e: np.ndarray, noise: np.ndarray | None,
                ny: int, d: int, layout: np.ndarray, g_min: np.ndarray, bound: float,
                out: np.ndarray, threads: int, lanes: int = 1, window: Window | None = None) -> ThreadStats:
        """Metrics-only runs (``nnbs_fast_metrics``), inputs as ``__call__``.

        Parameters
        ----------
        ny : int
            Outputs per sample.
        d : int
            Samples per weight snapshot of a full run (its weights are checked there).
        layout : ndarray of int32
            ``[nx, nr, nu, nsteps, x_off, r_off, u_off, g_off, k_window, nw, out_state...]``.
        g_min : ndarray (runs, nsteps)
            Each run's G^ floors (C-contiguous float64).
        bound : float
            Divergence bound on ``|x_i|``.
        out : ndarray (runs, nm)
            Written: the metrics (:data:`nnbs.sim.fast.metrics.METRIC_FIELDS`); with a
            ``window``, the same array from call to call (it holds the runs' sums until they end).
        lanes : int
            As ``__call__``.
        window : Window, optional
            Advance the runs still going to the window's end only; ``noise`` then holds the
            window's samples (runs, rows >= window samples, nx). Without: every run to its end,
            ``noise`` (runs, N + 1, nx).

        Returns
        -------
        ThreadStats
            What each C thread did.
        """
        (s0, p_buf, n_buf), nn = _inputs(s0, p, noise)
        if g_min.shape != (len(s0), layout[3]) or g_min.dtype != np.float64 or not g_min.flags.c_contiguous:
            raise ValueError(f"g_min {g_min.shape}: must be C-contiguous float64 (runs, nsteps) = "
                             f"({len(s0)}, {layout[3]})")
        N = len(e) - 1
        k0, rows, k_stop = (0, N + 1, N + 1) if window is None else (window.start, n_buf.shape[1], window.stop)
        resume = (None, None, None) if window is None else \
            (window.k.ctypes.data_as(ctypes.POINTER(ctypes.c_int)), _ptr(window.state), _ptr(window.carry))
        stats = ThreadStats.table(threads)
        status = self._metrics(len(s0), threads, lanes, _ptr(s0), _ptr(p_buf), p.shape[1], _ptr(e), e.shape[1],
                               _ptr(n_buf), nn, N, s0.shape[1], ny, d,
                               layout.ctypes.data_as(ctypes.POINTER(ctypes.c_int)), _ptr(g_min),
                               float(bound), _ptr(out), k0, rows, k_stop, *resume, _ptr(stats))
        if status:
            raise RuntimeError(f"{self.path}: nnbs_fast_metrics() returned {status}")
        return ThreadStats.of(stats)

    def carry_size(self, samples: int, layout: np.ndarray) -> int:
        """Values per run that :class:`Window` keeps between calls (numpy's pairwise sums of the
        RMSE window so far) for a horizon of ``samples`` samples and the ``layout`` of
        :meth:`metrics`."""
        return self._carry(samples, layout.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))


class Window:
    """What metrics-only runs carry from one call to the next when each call advances them by a
    window of samples (``nnbs_fast_metrics`` with ``k_stop``).

    Parameters
    ----------
    runs, ns, carry : int
        Runs, loop state size, values per run of :meth:`LoopLibrary.carry_size`.

    Attributes
    ----------
    start, stop : int
        The samples of the next call: ``start .. stop - 1``.
    k : ndarray of int32 (runs,)
        Each run's next sample; -1 once it has ended.
    state : ndarray (runs, ns)
        Each run's loop state at its next sample.
    carry : ndarray (runs, carry)
        Its sums so far.
    """

    def __init__(self, runs: int, ns: int, carry: int) -> None:
        self.start = self.stop = 0
        self.k = np.zeros(runs, dtype=np.intc)
        self.state = np.zeros((runs, ns))
        self.carry = np.zeros((runs, max(1, carry)))

    @property
    def going(self) -> np.ndarray:
        """bool (runs,): the runs that have not ended."""
        return self.k >= 0

    def tables(self, noise: NoiseStream, samples: int) -> Iterator[np.ndarray]:
        """The noise of each window in turn, for the calls that advance the runs through it.

        Parameters
        ----------
        noise : NoiseStream
            The runs' noise (:class:`nnbs.sim.loop.NoiseStream`), ``rows``
            samples per window.
        samples : int
            The horizon's ``N``: windows up to sample N.

        Yields
        ------
        numpy.ndarray
            The window's table (runs, rows, nx), drawn for the runs still going, with
            ``start`` and ``stop`` set; none once every run has ended.
        """
        for self.start in range(0, samples + 1, noise.rows):
            self.stop = min(self.start + noise.rows, samples + 1)
            if not self.going.any():
                return
            yield noise.draw(self.start, self.stop, self.going)


@dataclass(frozen=True)
class ThreadStats:
    """What the C threads of one call did, from the pool's own counters (``clock_gettime``).

    Parameters
    ----------
    cpu_s : tuple of float
        CPU seconds of each thread (``CLOCK_THREAD_CPUTIME_ID``).
    wall_s : tuple of float
        Wall seconds from each thread's start to its end.
    runs : tuple of int
        Runs each thread simulated.
    lane_calls : tuple of int
        Calls of the lanes function (one sample of every lane) each thread made.
    lane_busy : tuple of int
        Lanes with a run, summed over those calls (``lane_busy / (lanes x lane_calls)`` is the
        share of the lanes' work that was a run's).
    alone : tuple of int
        Samples each thread evaluated one run at a time: all of them without lanes, and with
        lanes those of the calls' ends, where no more than half the lanes had a run.
    """

    cpu_s: tuple[float, ...] = ()
    wall_s: tuple[float, ...] = ()
    runs: tuple[int, ...] = ()
    lane_calls: tuple[int, ...] = ()
    lane_busy: tuple[int, ...] = ()
    alone: tuple[int, ...] = ()

    @classmethod
    def table(cls, threads: int) -> np.ndarray:
        """The zeroed table a call's driver fills: one row per thread, one column per field in
        order (the driver's ``NNBS_STATS``).

        Parameters
        ----------
        threads : int

        Returns
        -------
        ndarray (max(1, threads), fields)
        """
        return np.zeros((max(1, threads), len(fields(cls))))

    @classmethod
    def of(cls, table: np.ndarray) -> ThreadStats:
        """From the driver's :meth:`table` (rows of threads that did not start dropped).

        Parameters
        ----------
        table : ndarray (threads, fields)
            CPU s, wall s, runs, lanes calls, busy lanes, samples alone, per thread.

        Returns
        -------
        ThreadStats
        """
        used = table[table[:, 1] > 0]
        return cls(tuple(used[:, 0].tolist()), tuple(used[:, 1].tolist()),
                   *(tuple(int(n) for n in used[:, j]) for j in range(2, table.shape[1])))

    def __add__(self, other: "ThreadStats") -> ThreadStats:
        """Per-thread sums of two calls (thread k of one with thread k of the other)."""
        n = max(len(self.cpu_s), len(other.cpu_s))
        pad = lambda v: list(v) + [0] * (n - len(v))
        return ThreadStats(*(tuple(a + b for a, b in zip(pad(getattr(self, f.name)), pad(getattr(other, f.name))))
                             for f in fields(self)))


@dataclass
class Chunk:
    """One C call of full runs.

    Parameters
    ----------
    buffers : list of ndarray
        Its output buffers ``[s_blocks, y]`` (at least as many runs as the call had).
    scan : ndarray of bool (runs,)
        The runs flagged for a divergence scan.
    threads : ThreadStats
        What the C threads did.
    seconds : float
        Its wall time, s.
    """

    buffers: list
    scan: np.ndarray
    threads: ThreadStats
    seconds: float


def _unreferenced(buffers: list) -> bool:
    """True when nothing but the list ``buffers`` refers to its arrays (no result views
    survive): a reference from the list, one from ``getrefcount``'s argument."""
    return all(sys.getrefcount(buffers[i]) == 2 for i in range(len(buffers)))


class BufferPool:
    """Output buffers ``[s_blocks, y]`` of one horizon, reused once no result refers to them.

    Parameters
    ----------
    shapes : tuple of (int, int)
        Per run, the shape of ``s_blocks`` ``(N/d + 1, ns)`` and of ``y`` ``(N + 1, ny)``.
    """

    def __init__(self, shapes: tuple[tuple[int, int], tuple[int, int]]) -> None:
        self.shapes = shapes
        self._pool: list[list[np.ndarray]] = []
        self._lock = threading.Lock()

    def take(self, n: int) -> list[np.ndarray]:
        """Buffers for a chunk of runs.

        Parameters
        ----------
        n : int
            Runs.

        Returns
        -------
        list of ndarray
            ``[s_blocks (>= n, N/d + 1, ns), y (>= n, N + 1, ny)]``: a pooled set that no
            result refers to any more (checked now), else fresh ones.
        """
        with self._lock:
            for k, buffers in enumerate(self._pool):
                if len(buffers[0]) >= n and _unreferenced(buffers):
                    return self._pool.pop(k)
        return [np.empty((n, *shape)) for shape in self.shapes]

    def give(self, buffers: list[np.ndarray], keep: int = POOL_SIZE) -> None:
        """Offer buffers back (reused only once no result refers to them); the pool keeps the
        last ``keep`` sets.

        Parameters
        ----------
        buffers : list of ndarray
            A set of :meth:`take`.
        keep : int
            Sets kept (default :data:`POOL_SIZE`; a batch on several workers keeps one each).
        """
        with self._lock:
            self._pool.append(buffers)
            del self._pool[:-max(1, keep)]
