"""validation.fastpath: the compiled horizon and the batch API reproduce the sampled-data run
(simulate_sampled to 1e-12, the numpy reference to 1e-8) on a short horizon; the cache keys."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from validation import reference
from validation.fastpath import CompileOptions, compile_horizon, simulate_batch, simulate_fast, structure_key
from validation.problem import build_problem
from validation.scenario import load_scenario, parse_scenario
from validation.simulate import simulate_sampled

FIELDS = ("t", "x", "r", "u", "Uz", "z", "G_hat", "t_w", "w")


def short(T: float = 0.3, x0=None, v0_bias=None, name=None, K=None):
    data = load_scenario("paper").to_dict()
    data["simulation"]["T"] = T
    if x0 is not None:
        data["simulation"]["x0"] = list(x0)
    if v0_bias is not None:
        data["channel"][0]["v0_bias"] = list(v0_bias)
    if name is not None:
        data["name"] = name
    if K is not None:
        data["channel"][1]["K"] = list(K)
    return parse_scenario(data)


@pytest.fixture(scope="session")
def options(tmp_path_factory):
    return CompileOptions(cache_dir=tmp_path_factory.mktemp("nnbs-cache"))


def assert_same(result, expected, tol=1e-12):
    assert result.status == expected.status
    for name in FIELDS:
        np.testing.assert_allclose(getattr(result, name), getattr(expected, name), rtol=0, atol=tol, err_msg=name)


def test_fast_path_equals_simulate_sampled_and_numpy_reference(options):
    sc = short()
    result = simulate_fast(sc, options)
    assert_same(result, simulate_sampled(build_problem(sc)))
    ref = reference.simulate_sampled(sc)
    np.testing.assert_allclose(result.x, ref["x"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(result.u[:-1], ref["u"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(result.w[-1], ref["w"], rtol=0, atol=1e-8)


def test_cache_in_process_and_on_disk(options):
    sc = short()
    first = compile_horizon(sc, options)
    assert compile_horizon(sc, options) is first                    # in-process
    assert first.library_path.parent == options.cache_dir and first.library_path.exists()
    assert first.library_path.with_suffix(".json").exists()
    # run-time numbers do not change the key; structure and horizon do
    assert structure_key(short(x0=[0.1] + [0.0] * 7, name="other"), options) == first.key
    assert structure_key(short(K=[9.0, 8.0]), options) != first.key
    assert structure_key(short(T=0.4), options) != first.key
    assert not list(options.cache_dir.glob(".build-*"))              # no build leftovers


def test_batch_equals_individual_runs(options):
    scenarios = [short(x0=[0.02 * k, 0, 0.01 * k, 0, 0, 0, -0.01 * k, 0], v0_bias=[0.0, -2.38383 + 0.1 * k],
                       name=f"run{k}") for k in range(3)]
    for threads in (1, 2):
        results = simulate_batch(scenarios, threads=threads, options=options)
        for sc, result in zip(scenarios, results):
            assert result.problem.name == sc.name
            assert_same(result, simulate_sampled(build_problem(sc)))
    assert len({id(compile_horizon(sc, options)) for sc in scenarios}) == 1   # one library


def test_run_batch_collect_and_divergence(options):
    compiled = compile_horizon(short(), options)
    problems = [replace(compiled.problem, x0=np.full(8, 0.01 * k)) for k in range(4)]
    finals = compiled.run_batch(problems, threads=2, collect=lambda r: r.x[-1])
    for p, final in zip(problems, finals):
        np.testing.assert_allclose(final, simulate_sampled(p).x[-1], rtol=0, atol=1e-12)
    diverging = replace(compiled.problem, divergence_bound=1e-3)
    result = compiled.run(diverging)
    assert result.status == "diverged"
    assert_same(result, simulate_sampled(diverging))


def test_rejects_bad_inputs(options):
    compiled = compile_horizon(short(), options)
    with pytest.raises(ValueError, match="threads"):
        compiled.run_batch([compiled.problem], threads=0)
    with pytest.raises(ValueError, match="entries"):
        compiled.run(replace(compiled.problem, x0=np.zeros(3)))
    with pytest.raises(ValueError, match="compiler"):
        CompileOptions(compiler="no-such-cc-nnbs")
