"""Robustness campaigns: thousands of perturbed closed loops (plant parameters, initial states
and weights drawn per run, sensor noise and delay, actuator saturation), metrics-only runs of
the compiled loop on a local thread pool or a Dask cluster (README "Robustness").

:mod:`.spec` the ``[campaign]`` table; :mod:`.keys` dotted keys onto a Problem; :mod:`.sampling`
what run k uses, from (seed, k); :mod:`.job` a campaign as data any process can run a chunk of;
:mod:`.engines` local and Dask; :mod:`.results` the result object; :mod:`.figures` its plots."""
from __future__ import annotations

from .engines import DaskEngine, Engine, LocalEngine
from .results import CampaignResult
from .run import campaign_job, run_campaign
from .sampling import draw_values, run_problem
from .spec import CampaignError, CampaignSpec, Distribution, load_campaign, parse_campaign

__all__ = ["run_campaign", "campaign_job", "CampaignResult", "CampaignSpec", "CampaignError",
           "Distribution", "parse_campaign", "load_campaign", "Engine", "LocalEngine",
           "DaskEngine", "draw_values", "run_problem", "replay_run"]


def replay_run(target, spec=None, run: int = 0, plugins=()):
    """Run ``run`` of a campaign alone with full trajectories: ``(problem, SimulationResult)``;
    its ``metrics()`` equal the campaign's row for that run (arguments as :func:`run_campaign`)."""
    from nnbs.sim.loop import noise_table
    from .job import prepared

    job = campaign_job(target, spec, plugins)
    p = prepared(job)
    if not 0 <= int(run) < p.spec.runs:
        raise CampaignError(f"{job.source}: run = {run}: must be in 0..{p.spec.runs - 1} "
                            f"(the campaign has {p.spec.runs} runs)")
    values = draw_values(p.spec, p.targets, [int(run)])[0]
    problem = run_problem(p.problem, p.targets, values)
    noise = noise_table(p.spec.loop, problem.samples, p.spec.seed, int(run)) if p.spec.loop.noisy else None
    return problem, p.horizon.run(problem, noise=noise)
