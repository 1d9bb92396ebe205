"""nnbs.sim.fast.horizon: the compiled horizon and the batch API reproduce the sampled-data run
(simulate_sampled exactly, the numpy reference to 1e-8) on a short horizon; the cache keys; runtime
parameters (one compile for many plant variants)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nnbs import oracle
from nnbs.sim.fast import batch, cache, horizon as fastpath
from nnbs.sim.fast.batch import chunk_results
from nnbs.sim.fast.horizon import CompileOptions, compile_horizon, simulate_batch, simulate_fast
from nnbs.scenarios.build import build_problem
from nnbs.scenarios.schema import load_scenario, parse_scenario
from nnbs.sim.sampled import loop_parameters, simulate_sampled

FIELDS = ("t", "x", "r", "u", "Uz", "z", "G_hat", "t_w", "w")


def short(T: float = 0.3, x0=None, v0_bias=None, name=None, K=None, coupling=None):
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
    if coupling is not None:
        data["controller"]["coupling"] = coupling
    return parse_scenario(data)


def problem(**kw):
    return build_problem(short(**kw))


@pytest.fixture(scope="session")
def options(tmp_path_factory):
    return CompileOptions(cache_dir=tmp_path_factory.mktemp("nnbs-cache"))


def assert_same(result, expected, tol=1e-12):
    assert result.status == expected.status
    for name in FIELDS:
        np.testing.assert_allclose(getattr(result, name), getattr(expected, name), rtol=0, atol=tol, err_msg=name)


def test_fast_path_equals_simulate_sampled_and_numpy_reference(options):
    sc = short()
    result = simulate_fast(build_problem(sc), options)
    assert_same(result, simulate_sampled(build_problem(sc)), tol=0)
    ref = oracle.simulate_sampled(oracle.quadrotor_loop(build_problem(sc)))
    np.testing.assert_allclose(result.x, ref["x"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(result.u[:-1], ref["u"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(result.w[-1], ref["w"], rtol=0, atol=1e-8)


def test_cache_in_process_and_on_disk(options, monkeypatch):
    monkeypatch.setattr(cache, "_LIBRARIES", {})          # as in a fresh process (other tests
    monkeypatch.setattr(fastpath, "_HORIZONS", {})        # loaded the same library elsewhere)
    first = compile_horizon(problem(), options)
    assert compile_horizon(first.problem, options) is first                      # in-process
    assert compile_horizon(problem(), options) is first                          # same structure
    assert first.library_path.parent == options.cache_dir and first.library_path.exists()
    assert first.library_path.with_suffix(".json").exists()
    # run-time numbers (x0, name, horizon, gains) do not change the library; structure does
    assert compile_horizon(problem(x0=[0.1] + [0.0] * 7, name="other"), options) is first
    assert compile_horizon(problem(T=0.4), options).key == first.key
    assert compile_horizon(problem(K=[9.0, 8.0]), options) is first
    assert compile_horizon(problem(coupling=True), options).key != first.key
    assert not list(options.cache_dir.glob(".build-*"))              # no build leftovers


def test_library_key_is_the_same_in_a_fresh_process(options):
    """The key hashes the serialized CasADi Functions, so another process finds the library."""
    import subprocess
    import sys
    code = ("from nnbs.sim.fast.horizon import CompileOptions, library_key, sample_parts; "
            "from nnbs.scenarios import load_scenario; "
            "from nnbs.scenarios.build import build_problem; "
            f"o = CompileOptions(cache_dir={str(options.cache_dir)!r}); "
            "print(library_key(*sample_parts(build_problem(load_scenario('paper'))), o))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == compile_horizon(build_problem(load_scenario("paper")), options).key


def test_batch_equals_individual_runs(options):
    problems = [problem(x0=[0.02 * k, 0, 0.01 * k, 0, 0, 0, -0.01 * k, 0],
                        v0_bias=[0.0, -2.38383 + 0.1 * k], name=f"run{k}") for k in range(3)]
    for threads in (1, 2):
        results = simulate_batch(problems, threads=threads, options=options)
        for p, result in zip(problems, results):
            assert result.problem is p
            assert_same(result, simulate_sampled(p), tol=0)
    assert len({id(compile_horizon(p, options)) for p in problems}) == 1   # one library


def test_hundred_masses_compile_once_and_equal_fresh_runs(options, monkeypatch):
    """A batch of 100 "paper" runs with 100 masses: one compile, 100 different runs, and ten of
    them (every 11th, the first and the last included) equal a fresh ``simulate_sampled`` of a
    scenario file with that mass, exactly (a fresh problem costs 0.1 s to build and run)."""
    base = load_scenario("paper").to_dict()
    base["simulation"]["T"] = 0.05
    masses = np.linspace(0.3, 0.7, 100)
    nominal = build_problem(parse_scenario(base))
    monkeypatch.setattr(cache, "COMPILE_COUNT", [0])
    monkeypatch.setattr(cache, "_LIBRARIES", {})
    fresh_cache = CompileOptions(cache_dir=options.cache_dir / "masses")
    results = simulate_batch([nominal.with_parameters({"plant.m": m}) for m in masses], threads=2,
                             options=fresh_cache)
    assert cache.COMPILE_COUNT[0] == 1
    for m, result in list(zip(masses, results))[::11]:
        data = load_scenario("paper").to_dict()
        data["simulation"]["T"], data["plant"]["m"] = 0.05, float(m)
        assert_same(result, simulate_sampled(build_problem(parse_scenario(data))), tol=0)
    assert len({float(r.x[-1, 1]) for r in results}) == 100          # the mass matters


def test_run_batch_collect_and_divergence(options):
    compiled = compile_horizon(problem(), options)
    problems = [replace(compiled.problem, x0=np.full(8, 0.01 * k)) for k in range(4)]
    finals = compiled.run_batch(problems, threads=2, collect=lambda r: r.x[-1])
    for p, final in zip(problems, finals):
        np.testing.assert_allclose(final, simulate_sampled(p).x[-1], rtol=0, atol=1e-12)
    diverging = replace(compiled.problem, divergence_bound=1e-3)
    result = compiled.run(diverging)
    assert result.status == "diverged"
    assert_same(result, simulate_sampled(diverging))


def test_an_infinite_command_ends_the_run(options):
    from test_nonfinite import overflowing_weights
    compiled = compile_horizon(problem(), options)
    bad = replace(compiled.problem, w0=overflowing_weights(compiled.problem))
    result = compiled.run(bad)
    assert result.status == "non-finite" and result.status_time == 0.0
    assert_same(result, simulate_sampled(bad))
    batch = compiled.run_batch([compiled.problem, bad], threads=2)
    assert [r.status for r in batch] == ["ok", "non-finite"]


def test_rejects_bad_inputs(options):
    compiled = compile_horizon(problem(), options)
    with pytest.raises(ValueError, match="threads"):
        compiled.run_batch([compiled.problem], threads=0)
    with pytest.raises(ValueError, match="does not fit"):
        compiled.run(problem(T=0.2))
    with pytest.raises(ValueError, match="compiler"):
        CompileOptions(compiler="no-such-cc-nnbs")


def test_run_from_k0_continues_a_long_run(options):
    """Two 0.3 s runs, the second from sample k0 = 300 on the end state of the first, equal the
    0.6 s run bit for bit; and the CasADi VM on the same shifted grid (``sampled_result`` with
    ``k0``) gives the same result."""
    from nnbs.sim.sampled import horizon_function, sampled_result
    long = compile_horizon(problem(T=0.6), options).run()
    part = compile_horizon(problem(T=0.3), options)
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
    s_blocks, y = fun(np.concatenate([p.x0, p.w0, p.p]), t[None, :])
    ns = p.plant.nx + p.w0.size
    assert_same(second, sampled_result(p, np.array(s_blocks)[:ns], np.array(y).T, d, k0=k0), tol=0)
    with pytest.raises(ValueError, match="k0"):
        part.run(k0=-1)


def test_sample_parts_equal_the_sample_function(options):
    """The fast path's sample function on the time features, with the gains as inputs, is the
    CasADi sample function with the gains as constants."""
    from nnbs.sim.fast.horizon import sample_parts
    from nnbs.sim.sampled import loop_parameters, sampled_step_function
    p = build_problem(short())
    full = sampled_step_function(p)
    sample, features = sample_parts(p)
    rng = np.random.default_rng(1)
    for t in (0.0, 0.0123, 7.5, 3599.999):
        s = np.concatenate([0.1 * rng.standard_normal(p.plant.nx), p.w0 + 0.01 * rng.standard_normal(p.w0.size)])
        for a, b in zip(sample(s, features(t), loop_parameters(p)), full(s, t, p.p)):
            assert np.array_equal(np.array(a), np.array(b))


def test_batch_chunks_reuse_buffers_safely(options, monkeypatch):
    """Many chunks (pipelined, buffers reused): a reducing ``collect`` and one that keeps views
    of the trajectories both give every run's own result."""
    compiled = compile_horizon(problem(T=0.05), options)
    problems = [replace(compiled.problem, x0=np.full(8, 0.002 * k)) for k in range(9)]
    expected = [compiled.run(p) for p in problems]
    monkeypatch.setattr(batch, "CHUNK_BYTES", 1)              # one run per chunk
    for threads in (1, 2):
        finals = compiled.run_batch(problems, threads, collect=lambda r: r.x[-1].copy())
        kept = compiled.run_batch(problems, threads, collect=lambda r: r.x)   # views stay alive
        for e, f, k in zip(expected, finals, kept):
            assert np.array_equal(f, e.x[-1]) and np.array_equal(k, e.x)
        per_chunk = compiled.batch_stats["lanes"]                  # one run per lane
        assert compiled.batch_stats["chunks"] == -(-9 // per_chunk) and compiled.batch_stats["c_s"] > 0


def test_runs_flagged_for_the_divergence_scan_are_those_numpy_finds(options):
    """The C driver flags a run for :func:`mark_divergence` exactly when its outputs or weight
    snapshots hold a non-finite value or a state beyond the run's bound (what a numpy pass over
    the trajectories finds); a flagged run that never fails stays "ok"."""
    from test_nonfinite import overflowing_weights
    compiled = compile_horizon(problem(T=0.05), options)
    nominal = compiled.problem
    peak = np.abs(compiled.run(nominal).x).max()
    problems = [nominal, replace(nominal, divergence_bound=1e-3), replace(nominal, w0=overflowing_weights(nominal)),
                replace(nominal, divergence_bound=float(peak)),            # exactly at the bound: not beyond
                replace(nominal, divergence_bound=float(np.nextafter(peak, 0)))]
    chunk = compiled.simulate_chunk(problems, 2, 0)
    n = len(problems)
    s_blocks, y = chunk.buffers[0][:n], chunk.buffers[1][:n]
    x = y[:, :, :nominal.plant.nx]
    bounds = np.array([p.divergence_bound for p in problems])
    with np.errstate(invalid="ignore"):
        beyond = (np.abs(x) > bounds[:, None, None]).any(axis=(1, 2))
    numpy_flags = beyond | ~np.isfinite(y).all(axis=(1, 2)) | ~np.isfinite(s_blocks).all(axis=(1, 2))
    assert chunk.scan.tolist() == numpy_flags.tolist() == [False, True, True, False, True]
    statuses = [r.status for r in chunk_results(compiled, problems, chunk, 0)]
    assert statuses == ["ok", "diverged", "non-finite", "ok", "diverged"]
    for p, result in zip(problems, compiled.run_batch(problems, threads=2)):
        assert_same(result, simulate_sampled(p), tol=0)


def test_threads_take_runs_one_after_another_and_report_their_work(options):
    """Every run is simulated once, by one of the C threads (each takes the next run when it is
    free); the pool's own counters give each thread's runs and CPU time."""
    compiled = compile_horizon(problem(T=0.05), options)
    problems = [replace(compiled.problem, x0=np.full(8, 0.001 * k)) for k in range(7)]
    expected = [compiled.run(p).x.copy() for p in problems]
    for threads in (1, 2, 3):
        kept = compiled.run_batch(problems, threads, collect=lambda r: r.x.copy())
        assert all(np.array_equal(k, e) for k, e in zip(kept, expected))
        stats = compiled.batch_stats
        assert sum(stats["c_thread_runs"]) == len(problems)
        assert len(stats["c_thread_runs"]) == threads and all(cpu > 0 for cpu in stats["c_thread_cpu_s"])
    out = compiled.run_metrics(np.stack([compiled.initial_state(p.x0, p.w0) for p in problems]),
                               np.stack([loop_parameters(p) for p in problems]), threads=2)
    assert len(out) == len(problems) and sum(compiled.metrics_threads.runs) == len(problems)


def test_lanes_equal_single_runs(options, monkeypatch):
    """With the lanes library (four runs at once per thread, each lane with its own sample and
    taking the next run when its run ends), batches and metrics-only runs equal one-run-at-a-time
    evaluation bit for bit: full trajectories for 11 runs (not a multiple of lanes x threads),
    and metrics of a noisy, delayed loop where some runs diverge early (lanes refilled)."""
    from nnbs.sim.loop import LoopModel
    monkeypatch.setattr(cache, "LANES_COMPILE_SAMPLES", 0)               # compile it for small batches
    compiled = compile_horizon(problem(T=0.05), options)
    probe = compiled.library_for(8, 2)[0]
    if probe.lanes < 2:
        pytest.skip("this processor runs no lanes (x86-64 with AVX2)")
    nominal = compiled.problem
    masses = np.linspace(0.3, 0.7, 11)
    problems = [nominal.with_parameters({"plant.m": float(m)}) for m in masses]
    problems[4] = replace(problems[4], divergence_bound=1e-3)
    for threads in (1, 2):
        assert compiled.library_for(len(problems), threads)[1] == 4
        for p, result in zip(problems, compiled.run_batch(problems, threads)):
            assert_same(result, simulate_sampled(p), tol=0)
        assert sum(compiled.batch_stats["c_thread_runs"]) == len(problems)
    loop = LoopModel(noise_std=(1e-3, 1e-1) * 4, delay_samples=1)
    noisy = compile_horizon(nominal, options, loop)
    rng = np.random.default_rng(5)
    runs = 13
    s0 = np.stack([noisy.initial_state(nominal.x0, nominal.w0)] * runs)
    P = np.stack([loop_parameters(nominal.with_parameters({"plant.Iz": float(v)})) for v in rng.uniform(0.3, 1.7, runs) * 0.0132])
    noise = rng.standard_normal((runs, nominal.samples + 1, nominal.plant.nx)) * (1 + 3 * (np.arange(runs) % 3 == 0))[:, None, None]
    in_lanes = noisy.run_metrics(s0, P, noise, threads=2)
    stats = noisy.metrics_threads
    assert noisy.library_for(runs, 2)[1] == 4
    # every sample of every run (up to its failure) evaluated once: in a lanes call with more than
    # half the lanes busy, or alone (the calls' ends)
    samples = np.where(in_lanes[:, 0] >= 0, in_lanes[:, 0] + 1, nominal.samples + 1).sum()
    assert sum(stats.lane_busy) + sum(stats.alone) == samples and sum(stats.alone) > 0
    assert all(2 * busy > 4 * calls for busy, calls in zip(stats.lane_busy, stats.lane_calls) if calls)
    one_by_one = np.concatenate([noisy.run_metrics(s0[i:i + 1], P[i:i + 1], noise[i:i + 1]) for i in range(runs)])
    assert np.array_equal(in_lanes, one_by_one, equal_nan=True)
    assert 0 < (in_lanes[:, 1] > 0).sum() < runs                  # some diverged, some did not


@pytest.mark.parametrize("lanes", [False, True], ids=["one-lane", "lanes"])
def test_noise_drawn_window_by_window_gives_the_metrics_of_full_runs(options, monkeypatch, lanes):
    """Metrics-only runs whose noise comes a window of samples at a time (one C call per window,
    each run's state and sums carried over) equal numpy's metrics of each full run with its whole
    noise table, bit for bit: windows of 37 samples (none ends on a leaf of the pairwise sum) and
    one window longer than the horizon, on one and two threads; runs that diverge mid-window are
    not drawn for after it."""
    from nnbs.sim.loop import LoopModel, NoiseStream, noise_table
    from nnbs.sim.fast.metrics import FAILURES
    monkeypatch.setattr(cache, "LANES_COMPILE_SAMPLES", 0)
    loop = LoopModel(noise_std=(1e-3, 2e-1) * 4, delay_samples=1)
    noisy = compile_horizon(problem(T=0.6), options, loop)
    nominal, runs = noisy.problem, 10
    library, available = noisy.library_for(runs, 2)
    if lanes and available < 2:
        pytest.skip("this processor runs no lanes (x86-64 with AVX2)")
    if not lanes:                                # one run at a time per thread
        monkeypatch.setattr(noisy, "library_for", lambda runs, threads: (library, 1))
    s0 = np.stack([noisy.initial_state(nominal.x0, nominal.w0)] * runs)
    varied = [nominal.with_parameters({"plant.m": float(m)}) for m in np.linspace(0.4, 0.6, runs)]
    P = np.stack([loop_parameters(p, loop) for p in varied])
    tables = [noise_table(loop, nominal.samples, 4, k) for k in range(runs)]
    full = [noisy.run(p, noise=table).metrics(window_start=0.1) for p, table in zip(varied, tables)]
    diverged = [f["diverged"] for f in full]
    assert 0 < sum(diverged) < runs
    for rows, threads in ((37, 1), (37, 2), (1000, 2)):
        stream = NoiseStream(loop, 4, range(runs), rows=rows, buffer=np.full((runs + 1, rows, 8), np.nan))
        out = noisy.run_metrics(s0, P, stream, threads=threads, window_start=0.1)
        assert (sum(noisy.metrics_threads.lane_calls) > 0) == lanes
        for i, f in enumerate(full):
            assert FAILURES[int(out[i, 1])] == f["status"] and (out[i, 0] >= 0) == f["diverged"]
            if f["diverged"]:
                assert out[i, 0] * nominal.Ts == f["diverged_at"]
            nan = lambda v: np.nan if v is None else v   # noqa: E731
            for j, c in enumerate(f["channels"].values()):
                assert np.array_equal([out[i, 2 + j], out[i, 6 + j], out[i, 10 + j]],
                                      [nan(c["rmse"]), nan(c["max_error"]), nan(c["peak_u"])], equal_nan=True)
        # the last window drawn: rows of the runs still going are their table's, the others'
        # were not drawn for (they ended in an earlier window)
        last = (nominal.samples // rows) * rows
        for i, table in enumerate(tables):
            drawn = stream.table[i, :nominal.samples + 1 - last]
            if not diverged[i] or rows > nominal.samples:
                assert np.array_equal(drawn, table[last:])
            elif out[i, 0] < last:
                assert not np.array_equal(drawn, table[last:])
    with pytest.raises(ValueError, match="a NoiseStream of 10 runs and 8 states is needed"):
        noisy.run_metrics(s0, P, NoiseStream(loop, 4, range(runs - 1)))
    with pytest.raises(ValueError, match="a NoiseStream is for metrics-only runs"):
        noisy.simulate_chunk(varied[:1], 1, noise=NoiseStream(loop, 4, [0]))


def test_the_c_call_releases_the_gil(options):
    """Another Python thread keeps running while the C threads simulate: it records times inside
    the call (with the GIL held through the call it could record none there)."""
    import threading
    import time
    compiled = compile_horizon(problem(T=0.3), options)
    # 400 runs: a call long enough that the middle half of it spans tens of the watcher's
    # 1 ms sleeps even with the other core busy (with 40 runs the test failed once in a full run)
    problems = [replace(compiled.problem, x0=np.full(8, 0.0001 * k)) for k in range(400)]
    compiled.run_batch(problems, threads=1)          # the time grid and the library choice, once
    seen, stop = [], threading.Event()

    def watch():
        while not stop.is_set():
            seen.append(time.perf_counter())
            time.sleep(0.001)
    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        start = time.perf_counter()
        compiled.run_batch(problems, threads=1, collect=lambda r: r.status)
        end = time.perf_counter()
    finally:
        stop.set()
        watcher.join()
    c_start = start + 0.25 * (end - start)
    c_end = end - 0.25 * (end - start)
    assert compiled.batch_stats["c_s"] > 0.5 * (end - start)        # the call is mostly C
    assert sum(c_start < t < c_end for t in seen) >= 3
