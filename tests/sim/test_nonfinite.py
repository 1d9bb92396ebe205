"""A non-finite value anywhere in the loop ends a run with status "non-finite" and its time, in
every simulator; never "ok"."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nnbs.sim.continuous import simulate_continuous
from nnbs.sim.results import mark_divergence
from nnbs.sim.sampled import simulate_sampled


def overflowing_weights(problem) -> np.ndarray:
    """``problem.w0`` with two finite entries of 1e308 in V of the altitude chain's first step (its
    bias and the node centred at 0): at x = 0, F^ = V^T Theta = 2e308 overflows to inf, so the
    command is -inf at the first sample while the state and the weights are still finite."""
    block = problem.controller.layout.block(0, 1, "V")
    w0 = problem.w0.copy()
    centre = int(np.argmin(np.abs(problem.controller.chains[0].basis[0].centres).sum(axis=1)))
    w0[block.start + centre] = w0[block.start + block.size - 1] = 1e308
    return w0


@pytest.mark.parametrize("simulate", [simulate_sampled, simulate_continuous], ids=["sampled", "continuous"])
def test_an_infinite_command_is_not_ok(problem, simulate):
    result = simulate(replace(problem, w0=overflowing_weights(problem), T=0.05))
    assert result.status == "non-finite" and result.status_time == 0.0
    assert result.diverged and result.message.startswith("command u[0] = -inf at t = 0 s")
    assert np.isfinite(result.x[0]).all() and np.isfinite(result.w[0]).all()
    metrics = result.metrics()
    assert metrics["status"] == "non-finite" and metrics["diverged_at"] == 0.0
    assert all(c["rmse"] is None for c in metrics["channels"].values())


def test_mark_divergence_names_the_signal_and_the_time(problem):
    result = simulate_sampled(replace(problem, T=0.05))
    assert result.status == "ok"
    result.Uz[7, 2] = np.inf                    # dead-zone output only: state still finite there
    mark_divergence(result)
    assert result.status == "non-finite" and result.status_time == pytest.approx(0.007)
    assert "dead-zone output Uz[2] = inf" in result.message and len(result.t) == 8


def test_nan_weights_are_found_between_the_samples_recorded(problem):
    result = simulate_sampled(replace(problem, T=0.05))
    result.w[-1, 3] = np.nan
    mark_divergence(result)
    assert result.status == "non-finite" and result.message.startswith("weights non-finite by t = ")


def test_state_beyond_bound_is_diverged_not_non_finite(problem):
    result = simulate_sampled(replace(problem, T=0.05, divergence_bound=1e-3))
    assert result.status == "diverged" and "left |x| <= 0.001" in result.message
