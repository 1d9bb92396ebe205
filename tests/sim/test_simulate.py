"""Closed-loop simulation: CasADi runs against the numpy reference and against each other, and
the paper's headline behaviour (README, Deviations)."""
import numpy as np
import pytest

from nnbs import oracle
from nnbs.scenarios.build import build_problem
from nnbs.scenarios.schema import load_scenario
from nnbs.sim.continuous import simulate_continuous
from nnbs.sim.sampled import simulate_sampled


@pytest.fixture(scope="module")
def paper_run():
    return simulate_sampled(build_problem(load_scenario("paper")))


def test_sampled_paper_equals_numpy_reference(paper_run):
    ref = oracle.simulate_sampled(oracle.quadrotor_loop(build_problem(load_scenario("paper"))))
    assert ref["diverged_at"] is None and paper_run.status == "ok"
    assert paper_run.x.shape == ref["x"].shape == (20001, 8)
    assert np.max(np.abs(paper_run.x - ref["x"])) <= 1e-8
    assert np.max(np.abs(paper_run.u[:-1] - ref["u"])) <= 1e-6
    assert np.max(np.abs(paper_run.w[-1] - ref["w"])) <= 1e-8


def test_paper_tracks_at_1khz(paper_run):
    metrics = paper_run.metrics()
    assert not metrics["diverged"]
    for name, channel in metrics["channels"].items():
        assert channel["rmse"] < 1e-2, name
    # README, Deviations orders of magnitude (independent study): z about 3e-3 m, angles about 1e-3 rad,
    # peak thrust about 6.4 N and torques about 0.43 N m
    assert 1e-3 < metrics["channels"]["z"]["rmse"] < 1e-2
    assert metrics["channels"]["z"]["peak_u"] == pytest.approx(6.4, rel=0.05)
    assert metrics["channels"]["phi"]["peak_u"] == pytest.approx(0.43, rel=0.05)


def test_paper_literal_diverges_at_1khz_and_tracks_at_10khz():
    sc = load_scenario("paper-literal")
    slow = simulate_sampled(build_problem(sc))
    assert slow.diverged and slow.status_time < 0.1
    assert slow.metrics()["diverged_at"] == slow.status_time
    assert np.all(np.isfinite(slow.x)) and len(slow.t) < 100   # truncated at the divergence
    fast = simulate_sampled(build_problem(sc.replace({"simulation.Ts": 1e-4})))
    assert fast.status == "ok"
    assert all(c["rmse"] < 1e-2 for c in fast.metrics()["channels"].values())


#: Stated tolerance between the continuous loop and the 10 kHz sampled loop (max over 20 s):
#: the zero-order hold delays the command by Ts/2 = 50 us. Positions (m, rad) 1e-5, rates 1e-3.
CONTINUOUS_VS_10KHZ = np.array([1e-5, 1e-3] * 4)


def test_continuous_agrees_with_sampled_10khz(paper_run):
    problem = build_problem(load_scenario("paper"))
    cont = simulate_continuous(problem)
    fine = simulate_sampled(build_problem(load_scenario("paper").replace({"simulation.Ts": 1e-4})))
    assert cont.status == "ok" and fine.status == "ok"
    assert cont.t == pytest.approx(fine.t[::10], abs=1e-12)
    dx_fine = np.max(np.abs(cont.x - fine.x[::10]), axis=0)   # 10 kHz samples on the 1 ms grid
    assert np.all(dx_fine <= CONTINUOUS_VS_10KHZ), dx_fine
    dx_coarse = np.max(np.abs(cont.x - paper_run.x), axis=0)
    assert np.all(dx_fine < dx_coarse)                         # the sampled loop converges
    for name, c in cont.metrics()["channels"].items():
        assert c["rmse"] == pytest.approx(fine.metrics()["channels"][name]["rmse"], rel=0.01)


def test_weights_are_recorded_and_bounded(paper_run):
    assert paper_run.t_w[0] == 0.0 and paper_run.t_w[-1] == pytest.approx(20.0)
    assert np.array_equal(paper_run.w[0], paper_run.problem.w0)
    assert np.all(np.isfinite(paper_run.w))
    assert paper_run.G_hat.min() >= 0.1 - 1e-15
