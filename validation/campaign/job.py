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
from typing import Any, Mapping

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

from .keys import Target, resolve_keys
from .sampling import draw_values, loop_inputs
from .spec import CampaignError, CampaignSpec, parse_campaign

__all__ = ["CampaignJob", "LOCAL_ONLY", "Prepared", "prepare", "prepared", "run_chunk", "NOISY_BATCH"]

#: Runs per C call when the loop is noisy (each run's noise table is (N + 1) x nx doubles: 1.3 MB
#: for 20 s at 1 kHz), so a chunk's memory stays bounded.
NOISY_BATCH = 16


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


def run_chunk(job: CampaignJob, start: int, stop: int, threads: int = 1,
              gains: Mapping[str, float] | None = None) -> tuple[int, np.ndarray, np.ndarray]:
    """Run one chunk of a campaign.

    Parameters
    ----------
    job : CampaignJob
        The campaign.
    start, stop : int
        Runs ``start .. stop - 1``.
    threads : int
        Worker threads, each making a batch's inputs and then running it on one C thread.
    gains : mapping of str to float, optional
        Gains and initial bias weights for every run of the chunk in place of the problem's
        (keys of :meth:`~nnbs.problem.Problem.with_gains`, e.g. ``channel.z.K[0]``): inputs of
        the compiled loop, so any number of candidates run on the job's one loop; run k still
        draws its perturbation and noise from ``(seed, k)`` alone (common random numbers).

    Returns
    -------
    (int, numpy.ndarray, numpy.ndarray)
        ``(start, values (n, keys), metrics (n, nm))``; metrics columns:
        :data:`nnbs.sim.fast.horizon.METRIC_FIELDS`.
    """
    p = prepared(job)
    runs = np.arange(start, stop)
    values = draw_values(p.spec, p.targets, runs)
    step = NOISY_BATCH if p.spec.loop.noisy else max(1, len(runs))
    if threads > 1:      # several calls per worker, at least one run per lane each
        step = min(step, max(p.horizon.options.lanes, worker_share(len(runs), threads)))
    batches = [slice(a, a + step) for a in range(0, len(runs), step)]

    parts: list = [None] * len(batches)
    tables: list = [None] * threads          # each worker's noise tables, reused batch after batch

    # ``threads`` workers, each making a batch's inputs (its noise tables, ~2 ms per run) and then
    # running it in a single-threaded C call (GIL released); none waits for another between
    # batches, and no thread beyond the ``threads`` is busy (a Dask worker's one thread is one core)
    def one_batch(i: int, w: int) -> None:
        b = batches[i]
        if p.spec.loop.noisy and tables[w] is None:
            tables[w] = np.empty((step, p.problem.samples + 1, len(p.spec.loop.noise_std)))
        ready = loop_inputs(p.problem, p.spec, p.targets, runs[b], values[b], p.horizon.initial_state, gains,
                            tables[w])
        parts[i] = p.horizon.run_metrics(ready.s0, ready.P, ready.noise, 1, p.spec.window_start)
    p.horizon.grid(0)                                      # made once, before the workers
    p.horizon.library_for(step, 1)
    on_workers(len(batches), threads, one_batch)
    metrics = np.concatenate(parts) if parts else np.empty((0, 0))
    return start, values, metrics
