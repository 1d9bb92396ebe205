"""validation.sim.fast.horizon: the compiled horizon and the batch API reproduce the sampled-data run
(simulate_sampled to 1e-12, the numpy reference to 1e-8) on a short horizon; the cache keys."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from validation.oracle import reference
from validation.sim.fast.horizon import (CompileOptions, compile_horizon, simulate_batch, simulate_fast, structure_key)
from validation.scenarios.quadrotor import build_problem
from validation.scenarios.schema import load_scenario, parse_scenario
from validation.sim.sampled import simulate_sampled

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


def test_cache_key_follows_the_controller_code(options, monkeypatch):
    """A change to the code that builds the sample function (symbolic, simulate, ...) must not
    reuse a library compiled from the old code."""
    from validation.sim.fast import horizon as fastpath
    before = structure_key(short(), options)
    monkeypatch.setattr(fastpath, "code_fingerprint", lambda: "edited controller")
    assert structure_key(short(), options) != before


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


def test_run_from_k0_continues_a_long_run(options):
    """Two 0.3 s runs, the second from sample k0 = 300 on the end state of the first, equal the
    0.6 s run bit for bit; and the CasADi VM on the same shifted grid (``sampled_result`` with
    ``k0``) gives the same result."""
    from validation.sim.sampled import horizon_function, sampled_result
    long = compile_horizon(short(T=0.6), options).run()
    part = compile_horizon(short(T=0.3), options)
    first = part.run()
    k0 = part.problem.samples
    second = part.run(replace(part.problem, x0=first.x[-1], w0=first.w[-1]), k0=k0)
    assert second.t[0] == long.t[k0] and np.array_equal(second.t, long.t[k0:])
    assert np.array_equal(second.t_w, long.t_w[len(first.t_w) - 1:])
    for name in ("x", "r", "u", "Uz", "z", "G_hat"):
        assert np.array_equal(getattr(second, name), getattr(long, name)[k0:]), name
    assert np.array_equal(second.w, long.w[len(first.w) - 1:])
    p = replace(part.problem, x0=first.x[-1], w0=first.w[-1])
    fun, d = horizon_function(p)
    t = (k0 + np.arange(p.samples)) * p.Ts
    s_blocks, y = fun(np.concatenate([p.x0, p.w0]), t[None, :])
    assert_same(second, sampled_result(p, np.array(s_blocks), np.array(y).T, d, k0=k0), tol=0)
    with pytest.raises(ValueError, match="k0"):
        part.run(k0=-1)


def test_sample_parts_equal_the_sample_function(options):
    """The fast path's sample function on the time features is the CasADi sample function."""
    from validation.sim.fast.horizon import sample_parts
    from validation.sim.sampled import sampled_step_function
    p = build_problem(short())
    full = sampled_step_function(p)
    sample, features = sample_parts(p)
    rng = np.random.default_rng(1)
    for t in (0.0, 0.0123, 7.5, 3599.999):
        s = np.concatenate([0.1 * rng.standard_normal(p.plant.nx), p.w0 + 0.01 * rng.standard_normal(p.w0.size)])
        for a, b in zip(sample(s, features(t)), full(s, t)):
            assert np.array_equal(np.array(a), np.array(b))


def test_batch_chunks_reuse_buffers_safely(options, monkeypatch):
    """Many chunks (pipelined, buffers reused): a reducing ``collect`` and one that keeps views
    of the trajectories both give every run's own result."""
    import validation.sim.fast.horizon as fastpath
    compiled = compile_horizon(short(T=0.05), options)
    problems = [replace(compiled.problem, x0=np.full(8, 0.002 * k)) for k in range(9)]
    expected = [compiled.run(p) for p in problems]
    monkeypatch.setattr(fastpath, "CHUNK_BYTES", 1)           # one run per chunk
    for threads in (1, 2):
        finals = compiled.run_batch(problems, threads, collect=lambda r: r.x[-1].copy())
        kept = compiled.run_batch(problems, threads, collect=lambda r: r.x)   # views stay alive
        for e, f, k in zip(expected, finals, kept):
            assert np.array_equal(f, e.x[-1]) and np.array_equal(k, e.x)
        assert compiled.batch_stats["chunks"] == -(-9 // threads) and compiled.batch_stats["c_s"] > 0
