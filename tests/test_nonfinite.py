"""A non-finite value anywhere in the loop ends a run with status "non-finite" and its time, in
every simulator; never "ok"."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from validation.scenarios.quadrotor import build_problem
from validation.scenarios.schema import load_scenario
from validation.sim.continuous import simulate_continuous
from validation.sim.results import mark_divergence
from validation.sim.sampled import simulate_sampled


def _zero_floor_problem(T: float = 0.05):
    """"paper" with g_min = 0 on step 2 of every chain and zero initial weights: G^(0) = 0, so
    eq. (17) divides by zero and the command is non-finite from the first sample. The scenario
    validator refuses this, so the dataclasses are edited directly (as a Python API user could)."""
    sc = load_scenario("paper")
    channels = tuple(replace(c, g_min=(c.g_min[0], 0.0), w0_bias=(c.w0_bias[0], 0.0)) for c in sc.channels)
    return build_problem(replace(sc, channels=channels, simulation=replace(sc.simulation, T=T)))


@pytest.mark.parametrize("simulate", [simulate_sampled, simulate_continuous], ids=["sampled", "continuous"])
def test_zero_floor_command_is_not_ok(simulate):
    result = simulate(_zero_floor_problem())
    assert result.status == "non-finite" and result.status_time == 0.0
    assert result.diverged and "command u" in result.message
    assert np.isfinite(result.x[0]).all() and not np.isfinite(result.u[0]).all()
    metrics = result.metrics()
    assert metrics["status"] == "non-finite" and metrics["diverged_at"] == 0.0
    assert all(c["rmse"] is None for c in metrics["channels"].values())


def test_nan_weight_ends_the_run_at_the_first_sample(problem):
    w0 = problem.w0.copy()
    w0[3] = np.nan
    result = simulate_sampled(replace(problem, w0=w0, T=0.05))
    assert result.status == "non-finite" and result.status_time == 0.0
    assert len(result.t) == 1


def test_mark_divergence_names_the_signal_and_the_time(problem):
    result = simulate_sampled(replace(problem, T=0.05))
    assert result.status == "ok"
    result.Uz[7, 2] = np.inf                    # dead-zone output only: state still finite there
    mark_divergence(result)
    assert result.status == "non-finite" and result.status_time == pytest.approx(0.007)
    assert "dead-zone output Uz[2] = inf" in result.message and len(result.t) == 8


def test_state_beyond_bound_is_diverged_not_non_finite(problem):
    result = simulate_sampled(replace(problem, T=0.05, divergence_bound=1e-3))
    assert result.status == "diverged" and "left |x| <= 0.001" in result.message
