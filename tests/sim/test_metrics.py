"""nnbs.sim.metrics' building blocks against values worked out by hand."""
import numpy as np

from nnbs.sim.metrics import finite_peak, settling_time


def test_settling_time_is_the_first_sample_after_the_last_one_outside_the_band():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert settling_time(t, np.array([1.0, -0.5, 0.01, 0.0]), 0.1) == 2.0
    assert settling_time(t, np.array([0.05, -0.05, 0.0, 0.0]), 0.1) == 0.0
    assert settling_time(t, np.array([0.0, 0.0, 0.0, -0.2]), 0.1) is None


def test_finite_peak_skips_non_finite_samples_and_is_none_without_any():
    assert finite_peak(np.array([[1.0, -3.0], [np.nan, np.inf]])) == 3.0
    assert finite_peak(np.array([np.nan, -np.inf])) is None
    assert finite_peak(np.empty(0)) is None
