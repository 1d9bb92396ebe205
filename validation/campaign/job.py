"""A campaign as plain data that any process can run a slice of: the scenario (its TOML layout)
and the spec. A process rebuilds the problem and compiles (or loads from the disk cache) the
metrics loop once, then runs any chunk of run indices; what a chunk returns depends on the run
indices alone (see :mod:`.sampling`), never on which process ran it or with how many threads."""
from __future__ import annotations

import hashlib
import json
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from nnbs.problem import Problem

from .keys import Target, resolve_keys
from .sampling import draw_values, loop_inputs
from .spec import CampaignSpec, parse_campaign

__all__ = ["CampaignJob", "prepared", "run_chunk", "NOISY_BATCH"]

#: Runs per C call when the loop is noisy (each run's noise table is (N + 1) x nx doubles: 1.3 MB
#: for 20 s at 1 kHz), so a chunk's memory stays bounded.
NOISY_BATCH = 16


@dataclass(frozen=True)
class CampaignJob:
    """``scenario``: the scenario as plain data (``Scenario.to_dict()``) or None when ``problem``
    is given directly (local engine only); ``spec``: the ``[campaign]`` table as plain data;
    ``source``: names the spec in error messages; ``plugins``: Python files of plant models the
    scenario may name (``--plugin``; every process imports them)."""

    scenario: dict | None
    spec: dict
    source: str = "<campaign>"
    problem: Any = None
    plugins: tuple[str, ...] = ()

    @property
    def ident(self) -> str:
        """SHA-256 of the scenario and spec data (names a campaign's resumable partial results)."""
        data = json.dumps([self.scenario, self.spec, list(self.plugins)], sort_keys=True, default=repr)
        if self.problem is not None:
            data += repr((self.problem.name, list(self.problem.parameters.items()),
                          self.problem.x0.tolist(), self.problem.T, self.problem.Ts))
        return hashlib.sha256(data.encode()).hexdigest()

    def __getstate__(self) -> dict:
        if self.problem is not None:
            raise TypeError("a campaign on a Problem without its scenario runs on the local engine "
                            "only: Dask workers rebuild the problem from scenario data")
        return dict(self.__dict__)

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)


class _Prepared:
    """A job's problem, spec, targets and compiled horizon in this process."""

    def __init__(self, job: CampaignJob) -> None:
        from nnbs.scenarios import known_plants, load_plugin
        from nnbs.scenarios.build import build_problem
        from nnbs.scenarios.schema import parse_scenario
        from nnbs.sim.fast.horizon import compile_horizon

        plants = known_plants([m for path in job.plugins for m in load_plugin(path)])
        self.spec: CampaignSpec = parse_campaign(job.spec, job.source)
        self.scenario = parse_scenario(job.scenario, job.source, plants) if job.scenario is not None else None
        model = plants.get(self.scenario.plant.model) if self.scenario is not None else None
        self.problem: Problem = job.problem if job.problem is not None else build_problem(self.scenario, plants)
        self.targets: list[Target] = resolve_keys(self.spec, self.problem, self.scenario, job.source, model)
        self.horizon = compile_horizon(self.problem, loop=self.spec.loop)


_PREPARED: dict[str, _Prepared] = {}
_LOCK = threading.Lock()


def prepared(job: CampaignJob) -> _Prepared:
    """The :class:`_Prepared` of ``job`` in this process (built and compiled once, then cached)."""
    with _LOCK:
        hit = _PREPARED.get(job.ident)
        if hit is None:
            if len(_PREPARED) >= 4:
                _PREPARED.pop(next(iter(_PREPARED)))
            hit = _PREPARED[job.ident] = _Prepared(job)
        return hit


def run_chunk(job: CampaignJob, start: int, stop: int, threads: int = 1) -> tuple[int, np.ndarray, np.ndarray]:
    """Runs ``start .. stop - 1`` of ``job``: ``(start, values (n, keys), metrics (n, nm))``
    (metrics columns: :data:`nnbs.sim.fast.horizon.METRIC_FIELDS`)."""
    p = prepared(job)
    runs = np.arange(start, stop)
    values = draw_values(p.spec, p.targets, runs)
    step = NOISY_BATCH if p.spec.loop.noisy else max(1, len(runs))
    batches = [slice(a, a + step) for a in range(0, len(runs), step)]

    def inputs(b: slice):
        return loop_inputs(p.problem, p.spec, p.targets, runs[b], values[b], p.horizon.initial_state)

    parts = []
    # the next batch's inputs (its noise tables, ~2 ms per run) are made while C runs this one
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = pool.submit(inputs, batches[0]) if batches else None
        for n in range(len(batches)):
            ready = pending.result()
            if n + 1 < len(batches):
                pending = pool.submit(inputs, batches[n + 1])
            parts.append(p.horizon.run_metrics(ready.s0, ready.P, ready.noise, threads,
                                               p.spec.window_start))
    metrics = np.concatenate(parts) if parts else np.empty((0, 0))
    return start, values, metrics
