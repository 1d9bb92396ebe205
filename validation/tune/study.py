"""The Optuna study of ``nnbs tune``: multi-objective, constraints honoured, trials asked in
batches whose runs are evaluated together and then told, stored in SQLite.

Reproducible and resumable: the sampler of each batch is made afresh with a seed drawn from
``(seed, trials so far)``, so what a batch asks depends only on the seed and the trials in the
storage; a batch's parameters and constraint values are in the storage as soon as they are asked
(the asking is not interrupted half-way), so after an interrupt the trials of the batch in flight
(left RUNNING) are evaluated again and told, and the study goes on exactly as it would have
without the interrupt (only their evaluation is lost).

A trial whose parameters repeat those of a finished trial, or of an earlier trial of its batch
(NSGA-II's crossover and mutation can return a parent unchanged), runs no campaign: it is told
those values, which are the ones its campaign would give (the runs depend only on the campaign's
seed and the gains)."""
from __future__ import annotations

import hashlib
import json
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
import optuna

from nnbs.campaign import CampaignSpec, campaign_job
from nnbs.interrupts import defer_interrupts
from nnbs.problem import Problem
from nnbs.scenarios.origin import scenario_of
from nnbs.sim.fast.cache import LANES_COMPILE_SAMPLES

from .constraints import CONSTRAINT_NAMES, linear_check
from .engine import BatchEngine
from .evaluate import evaluate
from .gains import GainTarget, field_values, runtime_gains
from .objectives import ObjectiveColumn, objective_values
from .pick import pick_trial
from .spec import TuneError, TuneSpec
from .trials import TrialRecord

__all__ = ["STUDY_NAME", "StudyProgress", "StudyOutcome", "run_study", "fingerprint"]

#: The study's name in ``study.db``.
STUDY_NAME = "nnbs-tune"


@dataclass(frozen=True)
class StudyProgress:
    """What the study reports after every batch.

    Parameters
    ----------
    done, total : int
        Trials told, trials of the study.
    seconds : float
        Since this process started the study.
    rate : float or None
        Trials per second in this process (None before the first batch).
    best : TrialRecord or None
        The trial the study's pick rule takes so far (None: none feasible yet).
    """

    done: int
    total: int
    seconds: float
    rate: float | None
    best: TrialRecord | None


@dataclass(frozen=True)
class StudyOutcome:
    """The finished study.

    Parameters
    ----------
    trials : list of TrialRecord
        Every trial, in number order.
    baseline : TrialRecord
        The scenario's own gains on the same runs.
    resumed_from : int
        Trials that were already told when this process started.
    seconds : float
        Wall time of this process's part, s.
    """

    trials: list[TrialRecord]
    baseline: TrialRecord
    resumed_from: int
    seconds: float


def fingerprint(problem: Problem, spec: CampaignSpec, tune: TuneSpec) -> str:
    """SHA-256 of what a study depends on: its scenario, tuning campaign and ``[tune]`` table,
    less the number of trials (a resumed study may raise it), the pick rule and the held-out
    campaign (neither changes a trial).

    Parameters
    ----------
    problem : Problem
    spec : CampaignSpec
    tune : TuneSpec

    Returns
    -------
    str
    """
    data = {"scenario": scenario_of(problem, "nnbs tune").to_dict(), "campaign": spec.to_dict(),
            "tune": {k: v for k, v in tune.to_dict().items() if k not in ("trials", "pick", "holdout")},
            "plugins": list(problem.origin.plugins)}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _distributions(targets: Sequence[GainTarget]) -> dict:
    return {t.key: optuna.distributions.FloatDistribution(t.range.low, t.range.high, log=t.range.log)
            for t in targets}


def _sampler(tune: TuneSpec, asked: int) -> optuna.samplers.BaseSampler:
    """The sampler of the batch after ``asked`` trials: seeded by ``(seed, asked)`` alone."""
    seed = int(np.random.SeedSequence([tune.seed, asked]).generate_state(1)[0])
    if tune.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    return optuna.samplers.NSGAIISampler(population_size=tune.batch, seed=seed)


def _open(storage: optuna.storages.BaseStorage, path: Path, key: str, cols: Sequence[ObjectiveColumn],
          resume: bool) -> optuna.Study:
    """The study in ``storage`` (the SQLite file ``path``): a new one, or with ``resume`` the one
    there (which must be of the same settings)."""
    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if STUDY_NAME in names and resume:
        study = optuna.load_study(study_name=STUDY_NAME, storage=storage)
        if study.user_attrs.get("fingerprint") != key:
            raise TuneError(f"{path}: holds a study of other settings (scenario, campaign or [tune] "
                            "table); run without --resume to start afresh, or use another --out")
        return study
    if STUDY_NAME in names:
        optuna.delete_study(study_name=STUDY_NAME, storage=storage)
    study = optuna.create_study(study_name=STUDY_NAME, storage=storage,
                                directions=["maximize" if c.maximise else "minimize" for c in cols])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        study.set_metric_names([c.label for c in cols])
    study.set_user_attr("fingerprint", key)
    return study


def _params_key(params: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
    """A trial's parameters as a key: two trials with the same key run the same campaign."""
    return tuple(sorted(params.items()))


def _record(trial: optuna.trial.FrozenTrial) -> TrialRecord:
    constraints = trial.constraints
    return TrialRecord(trial.number, dict(trial.params), None if trial.values is None else tuple(trial.values),
                       tuple(constraints[n] for n in CONSTRAINT_NAMES) if constraints else None,
                       trial.user_attrs.get("check"), trial.state.name)


def _best(records: Sequence[TrialRecord], cols: Sequence[ObjectiveColumn], rule: str,
          reference: Sequence[float]) -> TrialRecord | None:
    """The trial ``rule`` picks so far (None while no evaluated trial is feasible)."""
    if not any(r.feasible and r.values is not None for r in records):
        return None
    return pick_trial(records, cols, rule, reference)[0]


def run_study(problem: Problem, spec: CampaignSpec, tune: TuneSpec, targets: Sequence[GainTarget],
              cols: Sequence[ObjectiveColumn], engine: BatchEngine, path: Path, resume: bool = False,
              progress: Callable[[StudyProgress], None] | None = None) -> StudyOutcome:
    """Run (or continue) the study until it has ``tune.trials`` trials.

    Parameters
    ----------
    problem : Problem
        The tuning problem (the nominal one at the tuning horizon), made from a scenario.
    spec : CampaignSpec
        The tuning campaign.
    tune : TuneSpec
        The ``[tune]`` table.
    targets : sequence of GainTarget
        The searched keys on the scenario.
    cols : sequence of ObjectiveColumn
        The objectives.
    engine : BatchEngine
        Where the runs go.
    path : Path
        The SQLite file of the study.
    resume : bool
        Continue the study in ``path`` (else it is replaced).
    progress : callable, optional
        Called with a :class:`StudyProgress` after every batch.

    Returns
    -------
    StudyOutcome
    """
    start = time.perf_counter()
    scenario = scenario_of(problem, "nnbs tune")
    storage = optuna.storages.RDBStorage(f"sqlite:///{path}")
    study = _open(storage, path, fingerprint(problem, spec, tune), cols, resume)
    distributions = _distributions(targets)
    resumed_from = told = sum(t.state.is_finished() for t in study.get_trials(deepcopy=False))
    told_here = 0

    def candidate(params: dict) -> dict[str, float]:
        return runtime_gains(scenario, field_values(targets, params, scenario, tune.bias_follows_floor))

    job = campaign_job(problem, spec)       # the one compiled loop of every trial
    # every trial runs the same loop: the lanes library pays off on the study's runs, not one trial's
    lanes = (tune.trials + 1) * spec.runs * (problem.samples + 1) >= LANES_COMPILE_SAMPLES
    if "baseline" not in study.user_attrs:
        check = linear_check(problem)
        metrics = evaluate(job, [{}], engine, lanes)[0]
        study.set_user_attr("baseline", {"values": objective_values(cols, metrics, problem),
                                         "constraints": check.values(tune.constraints), "check": check.to_dict()})
    while True:
        trials = study.get_trials(deepcopy=False)
        pending = [t for t in trials if t.state == optuna.trial.TrialState.RUNNING]
        if not pending and len(trials) >= tune.trials:
            break
        if not pending:
            # a fresh sampler per batch, seeded by the trials asked before it (module docstring)
            study = optuna.load_study(study_name=STUDY_NAME, storage=storage, sampler=_sampler(tune, len(trials)))
            with defer_interrupts():
                for _ in range(min(tune.batch, tune.trials - len(trials))):
                    trial = study.ask(distributions)
                    check = linear_check(problem.with_gains(candidate(trial.params)))
                    for name, value in zip(CONSTRAINT_NAMES, check.values(tune.constraints)):
                        trial.set_constraint(name, value)
                    trial.set_user_attr("check", check.to_dict())
            pending = [t for t in study.get_trials(deepcopy=False) if t.state == optuna.trial.TrialState.RUNNING]
        values = {_params_key(t.params): t.values for t in trials        # nothing told since fetched
                  if t.state == optuna.trial.TrialState.COMPLETE}
        new = list(dict.fromkeys(k for k in (_params_key(t.params) for t in pending) if k not in values))
        metrics = evaluate(job, [candidate(dict(k)) for k in new], engine, lanes)
        values.update((k, objective_values(cols, m, problem)) for k, m in zip(new, metrics))
        for trial in pending:
            study.tell(trial.number, values[_params_key(trial.params)])
        told += len(pending)
        told_here += len(pending)
        if progress is not None:
            seconds = time.perf_counter() - start
            records = [_record(t) for t in study.get_trials(deepcopy=False)]
            progress(StudyProgress(told, tune.trials, seconds, told_here / seconds if seconds > 0 else None,
                                   _best(records, cols, tune.pick, study.user_attrs["baseline"]["values"])))
    base = study.user_attrs["baseline"]
    baseline = TrialRecord(-1, {t.key: t.scenario_value for t in targets}, tuple(base["values"]),
                           tuple(base["constraints"]), base["check"], "COMPLETE")
    records = [_record(t) for t in study.get_trials(deepcopy=False)]
    return StudyOutcome(records, baseline, resumed_from, time.perf_counter() - start)
