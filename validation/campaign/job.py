"""A campaign as plain data that any process can run a slice of: the spec and the scenario that
builds its problem (the problem's origin, its runtime values folded in). The process that made the
job runs its own Problem; another process (a Dask worker) rebuilds the problem from the scenario and
compiles (or loads from the disk cache) the metrics loop once, then runs any chunk of run indices;
what a chunk returns depends on the run indices alone (see :mod:`~nnbs.campaign.sampling`), never on
which process ran it or with how many threads."""
from __future__ import annotations

import hashlib
import json
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from nnbs.limits import campaign_size_problem
from nnbs.problem import Problem
from nnbs.scenarios import PlantModel, Scenario, known_plants, parse_scenario, plugin_models
from nnbs.scenarios.build import build_problem
from nnbs.scenarios.origin import origin_plants, scenario_of
from nnbs.sim.fast.cache import LANES_COMPILE_SAMPLES
from nnbs.sim.fast.batch import worker_share
from nnbs.sim.fast.horizon import compile_horizon
from nnbs.sim.fast.metrics import metric_columns
from nnbs.sim.fast.workers import on_workers
from nnbs.sim.loop import NOISE_WINDOW

from .keys import Target, resolve_keys
from .sampling import draw_values, loop_inputs
from .spec import CampaignError, CampaignSpec, parse_campaign

__all__ = ["CampaignJob", "LOCAL_ONLY", "Prepared", "prepare", "prepared", "run_chunk", "run_chunks", "ChunkParts",
           "Done", "split_runs", "NOISY_BATCH", "TAIL_BATCH", "TAIL_BATCHES"]

#: ``done(start, values (n, keys), metrics (n, nm))``: called once per finished chunk.
Done = Callable[[int, np.ndarray, np.ndarray], None]
#: Runs per batch when the loop is noisy: their noise is drawn a window of samples at a time
#: (:class:`~nnbs.sim.loop.NoiseStream`, 4 MB per worker for 8 states), one C call per window,
#: for the runs still going. The more runs a window's call has, the fewer of its lanes idle at its
#: end (one thread, 512 runs of paper-robustness: 6.2 CPU ms per run in 16-run batches, 5.9 in
#: 64-run ones).
NOISY_BATCH = 64
#: Runs of the batches that overlap the last ``threads x TAIL_BATCHES x TAIL_BATCH`` runs on
#: several workers, so that a worker that has run out of batches waits at most for a short one.
TAIL_BATCH = 16
#: See :data:`TAIL_BATCH`.
TAIL_BATCHES = 4


@dataclass(frozen=True)
class CampaignJob:
    """A campaign as plain data, which any process can run a chunk of.

    Parameters
    ----------
    spec : dict
        The ``[campaign]`` table as plain data (:meth:`CampaignSpec.to_dict`).
    source : str
        Names the spec in error messages.
    scenario : dict or None
        The scenario that builds the problem (:func:`nnbs.scenarios.origin.scenario_of`, plain
        data), from which other processes rebuild it; None for a problem built in Python (the
        local engine only).
    plugins : tuple of str
        Python files of the plant model the scenario names (every process imports them).
    key : str
        The library key of the compiled loop: a rebuilt problem must compile to the same loop.
    problem : Problem, optional
        The problem itself, in the process that made the job (never sent to another).
    """

    spec: dict
    source: str
    scenario: dict | None
    plugins: tuple[str, ...]
    key: str
    problem: Any = field(default=None, compare=False, repr=False)

    @property
    def ident(self) -> str:
        """SHA-256 of the campaign (names its checkpoints and its Dask tasks)."""
        data = json.dumps([self.scenario, self.spec, list(self.plugins), self.key], sort_keys=True, default=repr)
        if self.scenario is None:               # a problem built in Python: its runtime values
            p = self.problem
            data += repr((p.name, list(p.parameters.items()), p.x0.tolist(), p.w0.tolist(), p.T, p.Ts,
                          p.divergence_bound))
        return hashlib.sha256(data.encode()).hexdigest()

    def __getstate__(self) -> dict:
        if self.scenario is None:
            raise TypeError(LOCAL_ONLY)
        return {**self.__dict__, "problem": None}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)


#: Why a campaign on a problem built in Python cannot go to other processes.
LOCAL_ONLY = ("a campaign on a Problem built in Python (no scenario origin) runs on the local engine "
              "only: Dask workers rebuild the problem from its scenario")


class Prepared:
    """A campaign's problem, spec, the targets of its varied keys and its compiled loop, in this
    process.

    Parameters
    ----------
    problem : Problem
        The nominal problem.
    spec : CampaignSpec
        The validated spec.
    scenario : Scenario or None
        The problem's scenario (field names and allowed ranges of the keys), if it has one.
    model : PlantModel or None
        Its plant model (the ranges of the ``plant.*`` keys).
    """

    def __init__(self, problem: Problem, spec: CampaignSpec, scenario: Scenario | None,
                 model: PlantModel | None) -> None:
        self.problem, self.spec, self.scenario = problem, spec, scenario
        self.targets: list[Target] = resolve_keys(spec, problem, scenario, spec.source, model)
        too_large = campaign_size_problem(spec.runs, len(self.targets) + metric_columns(problem))
        if too_large:
            raise CampaignError(f"{spec.source}: campaign.runs = {spec.runs}: {too_large}", "campaign.runs", too_large)
        self.horizon = compile_horizon(problem, loop=spec.loop)
        if spec.runs * (problem.samples + 1) >= LANES_COMPILE_SAMPLES:   # several runs at once per thread
            self.horizon.prepare_lanes()


def _prepare_here(problem: Problem, spec: CampaignSpec) -> Prepared:
    """The :class:`Prepared` of a campaign on ``problem`` in this process (its scenario, if any,
    names the fields and their ranges)."""
    scenario, model = None, None
    if problem.origin is not None:
        scenario = scenario_of(problem, "a campaign")
        model = origin_plants(problem.origin)[scenario.plant.model]
    return Prepared(problem, spec, scenario, model)


def _rebuilt(job: CampaignJob) -> Prepared:
    """The :class:`Prepared` of a job that came from another process: its problem rebuilt from
    the scenario, which must compile to the loop the job names."""
    plants = known_plants(plugin_models(job.plugins))
    scenario = parse_scenario(job.scenario, job.source, plants)
    ready = Prepared(build_problem(scenario, plants), parse_campaign(job.spec, job.source), scenario,
                     plants[scenario.plant.model])
    if ready.horizon.key != job.key:
        raise RuntimeError(f"campaign {job.ident[:12]}: the problem rebuilt from its scenario compiles to "
                           f"loop {ready.horizon.key[:12]}, the job's is {job.key[:12]} (a problem "
                           "changed after it was made from its scenario must drop its origin)")
    return ready


_PREPARED: dict[str, Prepared] = {}
_LOCK = threading.Lock()


def _keep(ident: str, ready: Prepared) -> Prepared:
    """Keep ``ready`` under ``ident`` (the last four campaigns of this process); call with the lock."""
    if len(_PREPARED) >= 4:
        _PREPARED.pop(next(iter(_PREPARED)))
    _PREPARED[ident] = ready
    return ready


def prepare(problem: Problem, spec: CampaignSpec) -> CampaignJob:
    """The job of a campaign (every key, range and size checked and the loop compiled, or
    loaded from the disk cache, before any run), kept for this process's chunks.

    Parameters
    ----------
    problem : Problem
        The nominal problem.
    spec : CampaignSpec
        The validated spec.

    Returns
    -------
    CampaignJob
        Raises :class:`~nnbs.campaign.spec.CampaignError` (or
        :class:`~nnbs.problem.ProblemError`) naming the field.
    """
    ready = _prepare_here(problem, spec)
    job = CampaignJob(spec.to_dict(), spec.source, None if ready.scenario is None else ready.scenario.to_dict(),
                      () if problem.origin is None else problem.origin.plugins, ready.horizon.key, problem)
    with _LOCK:
        _keep(job.ident, ready)
    return job


def prepared(job: CampaignJob) -> Prepared:
    """The :class:`Prepared` of a job in this process (rebuilt and compiled once, then kept).

    Parameters
    ----------
    job : CampaignJob
        The job (made here, or received from another process).

    Returns
    -------
    Prepared
    """
    with _LOCK:
        hit = _PREPARED.get(job.ident)
        if hit is not None:
            return hit
        if job.problem is None:
            return _keep(job.ident, _rebuilt(job))
        return _keep(job.ident, _prepare_here(job.problem, parse_campaign(job.spec, job.source)))


class ChunkParts:
    """The pieces of chunks that come back in any order and from any thread: ``done(start,
    values, metrics)`` is called once per chunk, when all of its runs are in, with its pieces in
    run order (one call at a time).

    Parameters
    ----------
    done : callable
        ``done(start, values (n, keys), metrics (n, nm))``.
    """

    def __init__(self, done: Done) -> None:
        self._done = done
        self._parts: dict[tuple[int, int], dict[int, tuple[np.ndarray, np.ndarray]]] = {}
        self._lock, self._reporting = threading.Lock(), threading.Lock()

    def add(self, chunk: tuple[int, int], start: int, values: np.ndarray, metrics: np.ndarray) -> None:
        """One piece: runs ``start .. start + len(values) - 1`` of ``chunk`` ``(start, stop)``."""
        with self._lock:
            parts = self._parts.setdefault(chunk, {})
            parts[start] = (values, metrics)
            if sum(len(v) for v, _ in parts.values()) < chunk[1] - chunk[0]:
                return
            del self._parts[chunk]
        ordered = [parts[k] for k in sorted(parts)]
        with self._reporting:
            self._done(chunk[0], np.concatenate([v for v, _ in ordered]), np.concatenate([m for _, m in ordered]))


def run_chunks(job: CampaignJob, chunks: Sequence[tuple[int, int]], threads: int, done: Done,
               gains: Mapping[str, float] | None = None) -> None:
    """Run chunks of a campaign on ``threads`` workers that each take the next batch of runs of
    any chunk, so that no worker waits for another where one chunk ends and the next begins;
    each chunk is reported once all of its batches are back.

    Parameters
    ----------
    job : CampaignJob
        The campaign.
    chunks : sequence of (int, int)
        ``(first run, last run + 1)`` of each chunk.
    threads : int
        Worker threads, each drawing a batch's values, making its inputs and then running it on
        one C thread (with its noise, drawn a window at a time between the C calls).
    done : callable
        ``done(start, values (n, keys), metrics (n, nm))`` once per chunk, in the order the
        chunks finish, from the worker thread that finished it (one call at a time,
        :class:`ChunkParts`); metrics columns: :data:`nnbs.sim.fast.horizon.METRIC_FIELDS`.
    gains : mapping of str to float, optional
        Gains and initial bias weights for every run in place of the problem's (keys of
        :meth:`~nnbs.problem.Problem.with_gains`, e.g. ``channel.z.K[0]``): inputs of the
        compiled loop, so any number of candidates run on the job's one loop; run k still
        draws its perturbation and noise from ``(seed, k)`` alone (common random numbers).
    """
    p = prepared(job)
    batches = _batches(p, chunks, threads)
    joined = ChunkParts(done)
    tables: list = [None] * threads          # each worker's noise window, reused batch after batch

    # ``threads`` workers, each making a batch's inputs and then running it in single-threaded C
    # calls (GIL released; between them, the noise of the next window); none waits for another between
    # batches, and no thread beyond the ``threads`` is busy (a Dask worker's one thread is one core)
    def one_batch(i: int, w: int) -> None:
        chunk, a, b = batches[i]
        runs = np.arange(a, b)
        values = draw_values(p.spec, p.targets, runs)
        if p.spec.loop.noisy and tables[w] is None:
            tables[w] = np.empty((NOISY_BATCH, NOISE_WINDOW, len(p.spec.loop.noise_std)))
        ready = loop_inputs(p.problem, p.spec, p.targets, runs, values, p.horizon.initial_state, gains, tables[w])
        joined.add(chunk, a, values, p.horizon.run_metrics(ready.s0, ready.P, ready.noise, 1, p.spec.window_start))
    p.horizon.grid(0)                                      # made once, before the workers
    for size in sorted({b - a for _, a, b in batches}):
        p.horizon.library_for(size, 1)
    on_workers(len(batches), threads, one_batch)
    for start, stop in chunks:
        if start >= stop:                                  # an empty chunk has no batch
            done(start, np.empty((0, len(p.targets))), np.empty((0, metric_columns(p.problem))))


def split_runs(chunks: Sequence[tuple[int, int]], size: int, small: int,
               tail: int) -> list[tuple[tuple[int, int], int, int]]:
    """Pieces of chunks of runs: ``size`` runs each (a chunk's last piece can be shorter), and
    ``small`` where they overlap the last ``tail`` runs of all the chunks.

    Parameters
    ----------
    chunks : sequence of (int, int)
        ``(start, stop)`` run indices of each chunk.
    size, small, tail : int
        Runs (``size``, ``small`` >= 1).

    Returns
    -------
    list of ((int, int), int, int)
        ``(chunk, start, stop)`` per piece, in run order; none across a chunk's end.
    """
    later, pieces = sum(b - a for a, b in chunks), []
    for chunk in chunks:
        for k in range(chunk[0], chunk[1], size):
            stop = min(k + size, chunk[1])
            later -= stop - k
            step = small if later < tail else size
            pieces += [(chunk, j, min(j + step, stop)) for j in range(k, stop, step)]
    return pieces


def _batches(p: Prepared, chunks: Sequence[tuple[int, int]], threads: int) -> list[tuple[tuple[int, int], int, int]]:
    """The C calls' runs: for a noisy loop :data:`NOISY_BATCH` (:data:`TAIL_BATCH` at the end
    with several workers); else a whole chunk, with several workers no more than their share
    (:func:`~nnbs.sim.fast.batch.worker_share`), at least one run per lane."""
    if p.spec.loop.noisy:
        return split_runs(chunks, NOISY_BATCH, TAIL_BATCH, threads * TAIL_BATCHES * TAIL_BATCH if threads > 1 else 0)
    pieces = []
    for start, stop in chunks:
        step = max(1, stop - start)
        if threads > 1:
            step = min(step, max(p.horizon.options.lanes, worker_share(stop - start, threads)))
        pieces += [((start, stop), a, min(a + step, stop)) for a in range(start, stop, step)]
    return pieces


def run_chunk(job: CampaignJob, start: int, stop: int, threads: int = 1,
              gains: Mapping[str, float] | None = None) -> tuple[int, np.ndarray, np.ndarray]:
    """Run one chunk of a campaign (:func:`run_chunks` of that chunk alone).

    Parameters
    ----------
    job : CampaignJob
        The campaign.
    start, stop : int
        Runs ``start .. stop - 1``.
    threads : int
        Worker threads, each making a batch's inputs and then running it on one C thread.
    gains : mapping of str to float, optional
        See :func:`run_chunks`.

    Returns
    -------
    (int, numpy.ndarray, numpy.ndarray)
        ``(start, values (n, keys), metrics (n, nm))``; metrics columns:
        :data:`nnbs.sim.fast.horizon.METRIC_FIELDS`.
    """
    out: list[tuple[int, np.ndarray, np.ndarray]] = []
    run_chunks(job, [(start, stop)], threads, lambda *chunk: out.append(chunk), gains)
    return out[0]
