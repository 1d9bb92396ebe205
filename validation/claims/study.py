"""Run every experiment of the claims study on one scenario (see :func:`run_claims`)."""
from __future__ import annotations

import time
from dataclasses import asdict
from typing import Callable

from nnbs.scenarios.schema import Scenario, load_scenario

from . import variants as V
from .experiments import (FULL, ClaimsSettings, deadzone_claim, finite_time_claim, learning_claim,
                          sample_rate_claim, short_time_claim, uub_claim)
from .result import ClaimsResult

__all__ = ["CLAIM_IDS", "run_claims"]

#: Row ids, in report order.
CLAIM_IDS = ("finite_time", "uub", "learning", "deadzone_knowledge", "short_time", "sample_rate")


def run_claims(scenario: Scenario, settings: ClaimsSettings = FULL, *, option: Scenario | None = None,
               literal: Scenario | None = None, tuned: Scenario | None = None,
               progress: Callable[[str], None] = lambda text: None) -> ClaimsResult:
    """Every row of the study for ``scenario`` (a quadrotor scenario: the Theorem 4 row uses the
    quadrotor's f and g of the numpy oracle). ``option``: the finite-time design compared in the
    decay row (default: the shipped "paper-finite-time"); ``literal``: the literal reading
    (default "paper-literal"); ``tuned``: the scenario reported beside ``scenario`` (default
    "tuned"); ``progress(text)`` is called before each row."""
    if scenario.plant.model != "quadrotor":
        raise ValueError(f"run_claims: the study is written for the quadrotor of the paper (plant.model = "
                         f"'quadrotor'), scenario {scenario.name!r} has plant.model = {scenario.plant.model!r}")
    start = time.perf_counter()
    option = option or load_scenario("paper-finite-time")
    literal = literal or load_scenario("paper-literal")
    tuned = tuned or load_scenario("tuned")
    progress("finite time")
    claims = [finite_time_claim(scenario, option, settings)]
    progress("Theorem 4 (UUB)")
    claims.append(uub_claim(scenario, settings))
    progress("ablations")
    learning, ablations = learning_claim(scenario, settings)
    claims.append(learning)
    progress("dead-zone sweep")
    deadzone, sweep = deadzone_claim(scenario, settings)
    claims.append(deadzone)
    progress("settling times")
    claims.append(short_time_claim(scenario, literal, settings))
    progress("sample rates")
    claims.append(sample_rate_claim(scenario, literal, settings))
    horizon = (lambda sc: sc) if settings.horizon is None else (lambda sc: V.with_horizon(sc, settings.horizon))
    rows = V.run_metrics([horizon(scenario), horizon(tuned)], settings.threads)
    compared = {sc.name: V.rmse_row(m) for sc, m in zip((scenario, tuned), rows)}
    assert tuple(c.id for c in claims) == CLAIM_IDS
    return ClaimsResult(scenario.name, claims, ablations, sweep, compared, asdict(settings),
                        time.perf_counter() - start)
