"""``run_campaign``: a problem or scenario and a spec in, a :class:`~.results.CampaignResult`
out; chunks go to an engine, finished chunks can be kept in a checkpoint folder so that an
interrupted campaign resumes where it stopped."""
from __future__ import annotations

import io
import os
import shutil
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from nnbs.problem import Problem
from nnbs.scenarios import Scenario, known_plants, load_plugin, load_scenario
from nnbs.scenarios.schema import scenario_path, scenario_names

from .engines import Engine, make_engine
from .job import CampaignJob, prepared
from .results import CampaignResult
from .spec import CampaignError, CampaignSpec, load_campaign, parse_campaign

__all__ = ["run_campaign", "campaign_job", "Checkpoint"]

Progress = Callable[[int, int, float], None]


def _spec_of(spec: Any, scenario_file: Path | None) -> tuple[CampaignSpec, str]:
    if isinstance(spec, CampaignSpec):
        return spec, "<campaign>"
    if isinstance(spec, dict):
        return parse_campaign(spec), "<dict>"
    if spec is None:
        if scenario_file is None:
            raise CampaignError("<campaign>: campaign: missing required key; give a spec or a "
                                "scenario file with a [campaign] table")
        return load_campaign(scenario_file), str(scenario_file)
    return load_campaign(spec), os.fspath(spec)


def campaign_job(target: Problem | Scenario | str | os.PathLike, spec: Any = None,
                 plugins: Sequence[str | os.PathLike] = ()) -> CampaignJob:
    """The :class:`CampaignJob` of ``target`` (a Problem, a Scenario, a shipped scenario name or
    a scenario file) and ``spec`` (a CampaignSpec, a ``[campaign]`` dict, a TOML file, or None:
    the scenario file's own ``[campaign]`` table), validated (and compiled) before any run;
    ``plugins``: Python files of plant models the scenario may name."""
    plugins = tuple(str(Path(p).resolve()) for p in plugins)
    scenario_file = None
    if isinstance(target, (str, os.PathLike)):
        name = os.fspath(target)
        scenario_file = scenario_path(name) if name in scenario_names() else Path(name)
        target = load_scenario(target, known_plants([m for p in plugins for m in load_plugin(p)]))
    spec, source = _spec_of(spec, scenario_file)
    if isinstance(target, Scenario):
        job = CampaignJob(target.to_dict(), spec.to_dict(), source, plugins=plugins)
    elif isinstance(target, Problem):
        job = CampaignJob(None, spec.to_dict(), source, problem=target)
    else:
        raise TypeError(f"campaign target {target!r}: must be a Problem, a Scenario or a scenario name/file")
    prepared(job)              # every check (keys, ranges, sizes) and the compile, before any run
    return job


class Checkpoint:
    """Finished chunks of one campaign in ``folder/.partial-<campaign id>/`` (one ``.npz`` per
    chunk, written atomically); :meth:`clear` removes them once the outputs are written."""

    def __init__(self, folder: os.PathLike, job: CampaignJob) -> None:
        self.path = Path(folder) / f".partial-{job.ident[:16]}"

    def load(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        out = {}
        for f in sorted(self.path.glob("chunk-*.npz")) if self.path.is_dir() else []:
            with np.load(f) as data:
                out[int(data["start"])] = (data["values"], data["metrics"])
        return out

    def save(self, start: int, values: np.ndarray, metrics: np.ndarray) -> None:
        from nnbs.codegen.files import write_bytes_atomic
        buffer = io.BytesIO()
        np.savez(buffer, start=start, values=values, metrics=metrics)
        write_bytes_atomic(self.path / f"chunk-{start:09d}.npz", buffer.getvalue())

    def clear(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)


def run_campaign(target: Problem | Scenario | str | os.PathLike, spec: Any = None,
                 engine: str | Engine = "local", threads: int = 1, workers: int | None = None,
                 scheduler: str | None = None, progress: Progress | None = None,
                 checkpoint: os.PathLike | None = None, resume: bool = False,
                 plugins: Sequence[str | os.PathLike] = ()) -> CampaignResult:
    """Run the campaign ``spec`` on ``target`` (see :func:`campaign_job`) on ``engine``: "local"
    (``threads`` C threads), "dask" (an embedded LocalCluster of ``workers`` processes, or the
    cluster at ``scheduler``, ``"tcp://HOST:PORT"``) or an :class:`~.engines.Engine`.
    ``progress(done, total, seconds)`` is called after every chunk; ``checkpoint``: a folder
    keeping finished chunks (``resume``: reuse the chunks found there, else start afresh);
    ``plugins``: Python files of plant models the scenario may name (imported by every worker).
    Run k's values and metrics depend on ``(seed, k)`` alone: any engine gives the same result."""
    start_time = time.perf_counter()
    job = campaign_job(target, spec, plugins)
    p = prepared(job)
    runner = make_engine(engine, threads, workers, scheduler)
    runs, chunk = p.spec.runs, p.spec.chunk
    chunks = [(a, min(a + chunk, runs)) for a in range(0, runs, chunk)]
    store = Checkpoint(checkpoint, job) if checkpoint is not None else None
    finished = store.load() if store is not None and resume else {}
    if store is not None and not resume:
        store.clear()
    finished = {a: v for a, v in finished.items() if (a, min(a + chunk, runs)) in chunks}
    done_runs = sum(len(v[0]) for v in finished.values())

    def done(a: int, values: np.ndarray, metrics: np.ndarray) -> None:
        nonlocal done_runs
        finished[a] = (values, metrics)
        if store is not None:
            store.save(a, values, metrics)
        done_runs += len(values)
        if progress is not None:
            progress(done_runs, runs, time.perf_counter() - start_time)

    runner.run(job, [c for c in chunks if c[0] not in finished], done)
    order = sorted(finished)
    values = np.concatenate([finished[a][0] for a in order]) if order else np.empty((0, len(p.targets)))
    metrics = np.concatenate([finished[a][1] for a in order]) if order else np.empty((0, 0))
    if len(values) != runs:
        raise RuntimeError(f"campaign incomplete: {len(values)} of {runs} runs came back")
    c = p.problem.controller
    return CampaignResult(
        scenario=p.problem.name, seed=p.spec.seed, keys=p.spec.keys, values=values, metrics=metrics,
        channels=p.problem.channel_names,
        steps=[f"{ch.name}.{i + 1}" for ch in c.chains for i in range(ch.order)],
        units=p.problem.output_units, input_units=p.problem.input_units, Ts=p.problem.Ts,
        T=p.problem.T, window=(p.spec.window_start, p.problem.T),
        wall_time=time.perf_counter() - start_time, engine=runner.describe(), spec=job.spec)
