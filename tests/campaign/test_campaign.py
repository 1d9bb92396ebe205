"""Robustness campaigns on a Problem: spec checks before any work, metrics-only runs against full
runs, reproducibility over threads and engines (local, embedded LocalCluster, a real scheduler
with two worker processes, one of them killed while it runs a chunk), replay of one run, resume,
and what Dask workers rebuild from a problem's scenario."""
import csv
import io
import os
import signal
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nnbs.campaign import Checkpoint, CampaignError, parse_campaign, replay_run, run_campaign
from nnbs.campaign.engines import LocalEngine
from nnbs.campaign.job import prepared
from nnbs.campaign.run import campaign_job
from nnbs.cli.main import main
from nnbs.problem import ProblemError
from nnbs.scenarios import load_problem, load_scenario, scenario_path
from nnbs.sim import simulate_sampled
from nnbs.sim.sampled import loop_parameters
from nnbs.sim.fast.horizon import FAILURES, compile_horizon
from nnbs.sim.loop import LoopModel, NoiseStream, noise_table

T_SHORT = 2.5          # s: the metrics window [2, T] keeps 501 samples
SPEC = {"runs": 24, "seed": 5, "chunk": 4,
        "vary": {"plant.m": {"scale": [0.8, 1.2]}, "plant.Ix": {"scale": [0.8, 1.2]},
                 "channel.z.deadzone.s_r": {"uniform": [0.5, 1.5]},
                 "channel.phi.deadzone.h_l": {"normal": [0.4, 0.05]},
                 "simulation.x0[0]": {"uniform": [-0.05, 0.05]}},
        "sensor": {"noise_std": [1e-3, 1e-2] * 4, "delay_samples": 1},
        "actuator": {"saturation": [10.0, 1.0, 1.0, 1.0]}}


def _toml(spec: dict) -> str:
    """The ``[campaign]`` table of ``spec`` as TOML text."""
    lines = ["[campaign]"] + [f"{k} = {v}" for k, v in spec.items() if not isinstance(v, dict)]
    lines.append("[campaign.vary]")
    for key, dist in spec["vary"].items():
        (kind, pair), = dist.items()
        lines.append(f'"{key}" = {{ {kind} = {pair} }}')
    for table in ("sensor", "actuator"):
        if table in spec:
            lines.append(f"[campaign.{table}]")
            lines += [f"{k} = {v}" for k, v in spec[table].items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """A 2.5 s copy of "paper" as a file, its campaign file and its Problem."""
    folder = tmp_path_factory.mktemp("campaign")
    text = scenario_path("paper").read_text().replace("T = 20.0", f"T = {T_SHORT}", 1)
    (folder / "short.toml").write_text(text)
    (folder / "campaign.toml").write_text(_toml(SPEC))
    return folder / "short.toml", folder / "campaign.toml", load_problem(folder / "short.toml")


def _csv(result) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(result.header())
    writer.writerows(result.rows())
    return buffer.getvalue()


@pytest.fixture(scope="module")
def local(short):
    """The reference result: local engine, 2 threads."""
    return run_campaign(short[2], SPEC, threads=2)


# -- the spec ---------------------------------------------------------------------------------
BAD_SPECS = [
    ({"seed": 1}, "campaign.runs: missing required key"),
    ({"runs": 0}, "campaign.runs = 0: must be an integer >= 1"),
    ({"runs": 2.5}, "campaign.runs = 2.5: must be an integer"),
    ({"runs": 3, "seed": -1}, "campaign.seed = -1"),
    ({"runs": 3, "sead": 1}, "campaign.sead = 1: unknown key"),
    ({"runs": 3, "vary": {"plant.m": {"scale": [1.2, 0.8]}}}, "low <= high"),
    ({"runs": 3, "vary": {"plant.m": {"gauss": [1, 2]}}}, '"plant.m".gauss = [1, 2]: unknown distribution'),
    ({"runs": 3, "vary": {"plant.m": {"scale": [0.8]}}}, '"plant.m".scale = [0.8]: must be a list of 2'),
    ({"runs": 3, "vary": {"plant.m": {"scale": [0.8, 1.2], "uniform": [0, 1]}}}, "exactly one of"),
    ({"runs": 3, "vary": {"plant.m": {"normal": [0.5, 0.0]}}}, "std > 0"),
    ({"runs": 3, "vary": {"plant.m": {"uniform": [-0.1, 0.5]}}}, "allowed range"),
    ({"runs": 3, "vary": {"plant.m": {"scale": [-1.0, 1.2]}}}, "allowed range"),
    ({"runs": 3, "vary": {"channel.z.deadzone.s_r": {"normal": [-1.0, 0.1]}}}, "the mean -1"),
    ({"runs": 3, "vary": {"plant.mass": {"scale": [0.8, 1.2]}}}, '"plant.mass" = {\'scale\': [0.8, 1.2]}: names no field of \'paper\' (did you mean plant.m'),
    ({"runs": 3, "vary": {"channel.x.deadzone.s_r": {"scale": [0.8, 1.2]}}}, "names no field"),
    ({"runs": 3, "vary": {"channel.z.reference.omega": {"scale": [0.8, 1.2]}}}, "a structural field"),
    ({"runs": 3, "vary": {"simulation.Ts": {"scale": [0.8, 1.2]}}}, "a structural field"),
    ({"runs": 3, "vary": {"simulation.x0[8]": {"uniform": [0, 1]}}}, "state index 8 out of range"),
    ({"runs": 3, "vary": {"channel.z.w0_bias[2]": {"uniform": [0, 1]}}}, "names no initial bias weight"),
    ({"runs": 3, "vary": {"plant.m": [0.8, 1.2]}}, '"plant.m" = [0.8, 1.2]: must be a table'),
    ({"runs": 3, "sensor": {"noise_std": [0.1] * 7}}, "campaign.sensor.noise_std = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]: must have 8 entries"),
    ({"runs": 3, "sensor": {"noise_std": [-0.1] * 8}}, "campaign.sensor.noise_std[0] = -0.1"),
    ({"runs": 3, "sensor": {"delay_samples": 1.5}}, "campaign.sensor.delay_samples = 1.5"),
    ({"runs": 3, "sensor": {"delay_samples": 10 ** 6}}, "must be < the 2500 samples"),
    ({"runs": 3, "sensor": {"lag": 1}}, "campaign.sensor.lag = 1: unknown key"),
    ({"runs": 3, "actuator": {"saturation": [1.0, 0.0, 1.0, 1.0]}}, "campaign.actuator.saturation[1] = 0.0"),
    ({"runs": 3, "actuator": {"saturation": [1.0] * 3}}, "must have 4 entries (one per input)"),
    ({"runs": 3, "window_start": 5.0}, "campaign.window_start = 5: must be <= T = 2.5 s"),
]


@pytest.fixture()
def work(monkeypatch):
    """Counts the work a campaign starts: loops prepared (compiled or loaded) and chunks run."""
    import nnbs.campaign.engines as engines
    import nnbs.campaign.job as job
    counts = {"loops": 0, "chunks": 0}
    compile_horizon_, run_chunks_ = job.compile_horizon, engines.run_chunks

    def counted_compile(*args, **kwargs):
        counts["loops"] += 1
        return compile_horizon_(*args, **kwargs)

    def counted_chunks(job, chunks, *args, **kwargs):
        counts["chunks"] += len(chunks)
        return run_chunks_(job, chunks, *args, **kwargs)
    monkeypatch.setattr(job, "compile_horizon", counted_compile)
    monkeypatch.setattr(engines, "run_chunks", counted_chunks)
    return counts


@pytest.mark.parametrize("spec, message", BAD_SPECS, ids=[m for _, m in BAD_SPECS])
def test_bad_specs_are_rejected_before_any_run_naming_the_field(short, spec, message, work):
    with pytest.raises(CampaignError) as info:
        run_campaign(short[2], spec)
    assert message in str(info.value), str(info.value)
    assert work == {"loops": 0, "chunks": 0}           # no loop prepared, no run started


def test_the_work_counter_sees_a_good_spec_prepare_and_run(short, work):
    """The control of the test above: the same counters see a valid campaign's loop and chunks."""
    run_campaign(short[2], {"runs": 3, "chunk": 2})
    assert work == {"loops": 1, "chunks": 2}


def test_a_bad_campaign_file_exits_2_with_the_source_and_field(short, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('[campaign]\nruns = 3\n[campaign.vary]\n"plant.Iq" = { scale = [0.8, 1.2] }\n')
    assert main(["campaign", "--scenario", str(short[0]), "--campaign", str(path),
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f'{path}: campaign.vary."plant.Iq"' in err and "did you mean" in err and "plant.Ix" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, parts", [
    (["--runs", "0"], ["--runs", ">= 1"]),
    (["--threads", "0"], ["--threads", ">= 1"]),
    (["--workers", "1.5"], ["--workers", "integer"]),
    (["--dask", "--scheduler", "tcp://127.0.0.1:1"], ["--dask", "--scheduler", "one of them"]),
    (["--scheduler", "127.0.0.1:8786"], ["--scheduler 127.0.0.1:8786", "tcp://HOST:8786"]),
    (["--campaign", "nope.toml"], ["nope.toml: cannot read campaign file"]),
    (["--rounds", "3"], ["--rounds 3", "--bench"]),
    (["--bench", "--rounds", "0"], ["--rounds", ">= 1"]),
])
def test_bad_campaign_flags_are_one_line_naming_the_flag(short, tmp_path, capsys, argv, parts):
    try:
        code = main(["campaign", "--scenario", str(short[0]), "--out", str(tmp_path / "out"), *argv])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert all(part in err for part in parts), err
    assert not (tmp_path / "out").exists()


def test_unreadable_and_malformed_campaign_files_name_the_file(tmp_path):
    from nnbs.campaign import load_campaign
    with pytest.raises(CampaignError, match=f"{tmp_path / 'none.toml'}: cannot read campaign file"):
        load_campaign(tmp_path / "none.toml")
    (tmp_path / "bad.toml").write_text("[campaign\nruns = 3\n")
    with pytest.raises(CampaignError, match="bad.toml: TOML syntax error"):
        load_campaign(tmp_path / "bad.toml")
    (tmp_path / "empty.toml").write_text("runs = 3\n")
    with pytest.raises(CampaignError, match=r"empty.toml: campaign: missing required key; a \[campaign\] table"):
        load_campaign(tmp_path / "empty.toml")


def test_a_shipped_campaign_is_labelled_by_its_name_and_any_other_file_by_its_path(tmp_path):
    """Reports (a tuning study's) name a shipped campaign the same way on every machine; errors
    still name its file."""
    from nnbs.campaign import load_campaign
    shipped = load_campaign("paper-robustness")
    assert shipped.label == "paper-robustness" and Path(shipped.source).is_file()
    copy = tmp_path / "paper-robustness.toml"
    copy.write_text(Path(shipped.source).read_text())
    assert load_campaign(copy).label == str(copy) == load_campaign(copy).source
    assert parse_campaign({"runs": 3}).label == "<dict>"


def test_a_scenario_file_may_hold_its_campaign(short, tmp_path):
    path = tmp_path / "with.toml"
    path.write_text(short[0].read_text() + "\n" + _toml({**SPEC, "runs": 4}))
    problem = load_problem(path)
    assert campaign_job(problem, path).spec == parse_campaign({**SPEC, "runs": 4}).to_dict()
    result = run_campaign(problem, path)
    assert result.runs == 4 and result.keys == list(SPEC["vary"])


# -- metrics-only runs ------------------------------------------------------------------------
@pytest.mark.parametrize("loop", [LoopModel(), LoopModel(noise_std=[1e-3, 1e-2] * 4, delay_samples=2,
                                                         saturation=[9.0, 0.5, 0.5, 0.5]),
                                  LoopModel(delay_samples=30)], ids=["nominal", "noise-delay-saturation", "diverging"])
def test_metrics_only_runs_equal_the_metrics_of_full_runs(short, loop):
    problem = short[2]
    horizon = compile_horizon(problem, loop=loop)
    problems = [problem, problem.with_parameters({"plant.m": 0.55, "channel.z.deadzone.s_r": 0.6})]
    noise = np.stack([noise_table(loop, problem.samples, 3, k) for k in range(2)]) if loop.noisy else None
    s0 = np.stack([horizon.initial_state(p.x0, p.w0) for p in problems])
    out = horizon.run_metrics(s0, np.stack([loop_parameters(p) for p in problems]), noise, threads=2)
    for i, p in enumerate(problems):
        full = horizon.run(p, noise=None if noise is None else noise[i]).metrics()
        assert (out[i, 0] >= 0) == full["diverged"] and FAILURES[int(out[i, 1])] == full["status"]
        if full["diverged"]:
            assert out[i, 0] * problem.Ts == full["diverged_at"] and full["diverged_at"] < 0.2
        for j, c in enumerate(full["channels"].values()):
            nan = lambda v: np.nan if v is None else v   # noqa: E731
            assert np.array_equal([out[i, 2 + j], out[i, 6 + j], out[i, 10 + j]],
                                  [nan(c["rmse"]), nan(c["max_error"]), nan(c["peak_u"])], equal_nan=True)
            assert list(out[i, 14 + 2 * j:16 + 2 * j]) == c["floor_fraction"]
    if loop.saturation is not None:
        assert np.all(out[:, 10:14] <= np.array(loop.saturation))


def test_the_nominal_loop_model_changes_nothing(short):
    problem = short[2]
    assert compile_horizon(problem, loop=LoopModel()) is compile_horizon(problem)
    assert compile_horizon(problem, loop=LoopModel(delay_samples=1)).key != compile_horizon(problem).key


def test_delay_makes_the_controller_see_the_past_state(short):
    """One sample of delay: the controller's first two commands both come from x0."""
    problem = replace(short[2], x0=[0.3] + [0.0] * 7)
    delayed = compile_horizon(problem, loop=LoopModel(delay_samples=1)).run(problem)
    plain = compile_horizon(problem).run(problem)
    assert np.array_equal(delayed.u[0], plain.u[0]) and np.array_equal(delayed.x[1], plain.x[1])
    assert not np.array_equal(delayed.u[1], plain.u[1])


def test_noise_depends_on_seed_and_run_only():
    loop = LoopModel(noise_std=[1.0] * 8)
    a = noise_table(loop, 1000, 1, 7)
    assert np.array_equal(a, noise_table(loop, 1000, 1, 7))
    assert not np.array_equal(a, noise_table(loop, 1000, 1, 8))
    assert not np.array_equal(a, noise_table(loop, 1000, 2, 7))
    assert abs(a.std() - 1.0) < 0.02 and abs(a.mean()) < 0.02


def test_noise_table_is_numpys_philox_normals_times_the_stds():
    loop = LoopModel(noise_std=[1e-3, 1e-2] * 4)
    drawn = np.random.Generator(np.random.Philox(key=1, counter=[0, 0, 1, 7])).standard_normal((1001, 8))
    assert np.array_equal(noise_table(loop, 1000, 1, 7), drawn * np.asarray(loop.noise_std))


def test_a_noise_stream_draws_each_runs_table_window_by_window():
    loop = LoopModel(noise_std=[1e-3, 1e-2] * 4)
    stream = NoiseStream(loop, 1, [7, 9], rows=300)
    windows, going = [], np.array([True, True])
    for start in range(0, 1001, 300):
        windows.append(stream.draw(start, min(start + 300, 1001), going)[:, :min(300, 1001 - start)].copy())
    for i, run in enumerate([7, 9]):
        assert np.array_equal(np.concatenate([w[i] for w in windows]), noise_table(loop, 1000, 1, run))
    with pytest.raises(ValueError, match="the next window starts at sample 1001"):
        stream.draw(0, 300, going)
    with pytest.raises(ValueError, match=r"\(>= 2, 300, 8\)"):
        NoiseStream(loop, 1, [7, 9], rows=300, buffer=np.empty((2, 299, 8)))
    with pytest.raises(ValueError, match="rows = 0: must be >= 1"):
        NoiseStream(loop, 1, [7, 9], rows=0)


# -- reproducibility ---------------------------------------------------------------------------
def test_one_or_two_threads_and_chunking_give_the_same_runs(short, local):
    one = run_campaign(short[2], {**SPEC, "chunk": 7}, threads=1)
    assert _csv(one) == _csv(local)
    assert local.runs == 24


def test_noisy_batches_are_short_only_at_the_end_of_a_job_on_several_workers(short, local, monkeypatch):
    """A noisy loop's C calls take NOISY_BATCH runs, and TAIL_BATCH where they overlap the last
    threads x TAIL_BATCHES x TAIL_BATCH runs on several workers (here 8 and 2, the last 4 runs
    of two workers); the runs are the same."""
    import nnbs.campaign.job as job
    from nnbs.sim.fast.horizon import CompiledHorizon
    monkeypatch.setattr(job, "NOISY_BATCH", 8)
    monkeypatch.setattr(job, "TAIL_BATCH", 2)
    monkeypatch.setattr(job, "TAIL_BATCHES", 1)
    sizes, run_metrics = [], CompiledHorizon.run_metrics
    monkeypatch.setattr(CompiledHorizon, "run_metrics", lambda self, s0, *a, **k: sizes.append(len(s0)) or
                        run_metrics(self, s0, *a, **k))
    for threads, expected in ((2, [2, 2, 2, 2, 8, 8]), (1, [8, 8, 8])):
        sizes.clear()
        assert _csv(run_campaign(short[2], {**SPEC, "chunk": 24}, threads=threads)) == _csv(local)
        assert sorted(sizes) == expected


def test_chunks_on_two_workers_are_each_reported_once_as_run_alone(short):
    """run_chunks hands the batches of every chunk to the workers in one go: each chunk (here of
    5, 19 and 0 runs) is reported once, with the values and metrics it has when run alone."""
    from nnbs.campaign.job import run_chunk, run_chunks
    job = campaign_job(short[2], SPEC)
    reported = {}

    def done(start, values, metrics):
        assert start not in reported
        reported[start] = (values, metrics)
    run_chunks(job, [(0, 5), (5, 24), (24, 24)], 2, done)
    assert sorted(reported) == [0, 5, 24] and reported[5][0].shape[0] == 19 and reported[24][1].shape[0] == 0
    for start, stop in [(0, 5), (5, 24)]:
        _, values, metrics = run_chunk(job, start, stop, 1)
        assert np.array_equal(reported[start][0], values)
        assert np.array_equal(reported[start][1], metrics, equal_nan=True)


def test_the_varied_values_reach_the_loop(local):
    """Behaviour, not bookkeeping: the altitude error falls with the steeper z dead-zone slope
    (the loop gain of the z channel), as in README "Robustness" (-0.90 over 10 000 runs), and
    every run's error differs from the others'."""
    z = local.channels.index("z")
    assert local.sensitivity()["channel.z.deadzone.s_r"]["z"] < -0.5
    assert len(set(local.metrics[local.ok][:, 2 + z])) == int(local.ok.sum()) > 10


def test_a_varied_mass_equals_a_plain_simulation_with_that_mass(short):
    spec = {"runs": 3, "seed": 2, "vary": {"plant.m": {"scale": [0.8, 1.2]}}}
    result = run_campaign(short[2], spec)
    for k in range(3):
        scenario = load_scenario(short[0]).replace({"plant.m": float(result.values[k, 0])})
        metrics = simulate_sampled(scenario.problem()).metrics()
        row = dict(zip(result.header(), list(result.rows())[k]))
        for name, c in metrics["channels"].items():
            assert float(row[f"rmse.{name}"]) == c["rmse"] and float(row[f"peak_u.{name}"]) == c["peak_u"]
            assert float(row[f"max_error.{name}"]) == c["max_error"]
    assert len(set(result.values[:, 0])) == 3


def test_replay_of_run_k_reproduces_its_row_exactly(short, local, tmp_path):
    out = tmp_path / "replay"
    assert main(["simulate", "--scenario", str(short[0]), "--campaign", str(short[1]), "--run", "13",
                 "--out", str(out)]) == 0
    import json
    metrics = json.loads((out / "paper-campaign-run13" / "metrics.json").read_text())
    row = dict(zip(local.header(), list(local.rows())[13]))
    for name, c in metrics["channels"].items():
        for key in ("rmse", "max_error", "peak_u"):
            assert float(row[f"{key}.{name}"]) == c[key]
    assert (out / "paper-campaign-run13" / "fig2_outputs.png").stat().st_size > 10_000
    problem, _ = replay_run(short[2], short[1], 13)
    assert problem.parameters["plant.m"] == float(row["plant.m"])
    assert problem.x0[0] == float(row["simulation.x0[0]"])


class _Interrupt(LocalEngine):
    """Stops (like Ctrl-C) after ``chunks`` chunks."""

    def __init__(self, chunks: int) -> None:
        super().__init__(1)
        self.chunks, self.ran = chunks, []

    def run(self, job, chunks, done):
        self.ran += list(chunks)
        for n, c in enumerate(chunks):
            if n == self.chunks:
                raise KeyboardInterrupt
            super().run(job, [c], done)


def test_an_interrupted_campaign_leaves_no_output_and_resumes(short, local, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run_campaign(short[2], SPEC, engine=_Interrupt(2), checkpoint=Checkpoint(tmp_path))
    assert not (tmp_path / "runs.csv").exists() and len(list(tmp_path.glob(".partial-*/chunk-*.npz"))) == 2
    rest = _Interrupt(99)
    result = run_campaign(short[2], SPEC, engine=rest, checkpoint=Checkpoint(tmp_path, resume=True))
    assert len(rest.ran) == 4 and rest.ran[0] == (8, 12)          # 6 chunks of 4, 2 done before
    assert _csv(result) == _csv(local)
    result.save(tmp_path, figures=False)
    assert (tmp_path / "runs.csv").read_text() == _csv(local)


def test_cli_outputs_and_figures(short, local, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["campaign", "--scenario", str(short[0]), "--campaign", str(short[1]), "--out", str(out),
                 "--threads", "2"]) == 0
    assert (out / "runs.csv").read_text() == _csv(local)
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    assert header == ["run", "seed", *SPEC["vary"], "status", "diverged_at"] + \
        [f"{m}.{c}" for c in ("z", "phi", "theta", "psi") for m in ("rmse", "max_error", "peak_u")]
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 24 and len(summary["worst"]) == 10
    assert set(summary["sensitivity_ranking"]) == set(SPEC["vary"])
    rmse_z = np.array([float(r["rmse.z"]) for r in csv.DictReader(io.StringIO(_csv(local)))])
    assert summary["channels"]["z"]["rmse"]["p50"] == np.percentile(rmse_z, 50)
    text = capsys.readouterr()
    assert "| z |" in (out / "summary.md").read_text() and "nnbs campaign: 24/24 runs" in text.err
    for name in ("rmse_histograms", "rmse_vs_plant_m", "success_map"):
        assert (out / f"{name}.png").stat().st_size > 10_000
    assert not list(out.glob(".partial-*")) and not list(out.glob("*.tmp*"))


# -- Dask --------------------------------------------------------------------------------------
def test_embedded_local_cluster_gives_the_same_runs(short):
    """The embedded cluster's workers run the problem with the runtime values it was given after
    it was made (here a heavier yaw inertia and a start off hover): on Linux they are forked from
    this process, elsewhere they rebuild it from its scenario (as real workers do, tested below)."""
    changed = replace(short[2].with_parameters({"plant.Iz": 9e-3}), x0=[0.02] + [0.0] * 7)
    result = run_campaign(changed, SPEC, engine="dask", workers=2)
    assert _csv(result) == _csv(run_campaign(changed, SPEC, threads=2))
    assert _csv(result) != _csv(run_campaign(short[2], SPEC, threads=2))


def test_dask_tasks_smaller_than_chunks_give_the_same_runs(short, monkeypatch):
    """Chunks split into Dask tasks (here 4 runs into 2 + 2, the last 8 runs into single runs)
    are joined back in run order: the runs, their values and metrics equal the local engine's.
    The embedded cluster's workers run with its quiet settings (no profiler, slow monitors),
    Dask's defaults outside it; Dask's loggers are at ERROR here and in the workers while the
    cluster lives, and at their own level again after."""
    import logging

    import dask
    from distributed import default_client

    import nnbs.campaign.engines as engines
    monkeypatch.setattr(engines, "TASK_RUNS", 1)
    assert [b - a for _, a, b in engines.split_tasks([(4 * k, 4 * k + 4) for k in range(6)], 2)] == [2] * 8 + [1] * 8
    keys = sorted(engines.EMBEDDED_CLUSTER_CONFIG)
    seen = []

    def level() -> int:
        return logging.getLogger("distributed.worker").getEffectiveLevel()

    def progress(done, total, seconds):
        if not seen:
            seen.extend(default_client().run(lambda: [dask.config.get(k) for k in keys] + [level()]).values())
            seen.append(level())
    before = level()
    result = run_campaign(short[2], SPEC, engine="dask", workers=2, progress=progress)
    assert seen == [[engines.EMBEDDED_CLUSTER_CONFIG[k] for k in keys] + [logging.ERROR]] * 2 + [logging.ERROR]
    assert [dask.config.get(k) for k in keys] != seen[0][:-1] and level() == before < logging.ERROR
    assert _csv(result) == _csv(run_campaign(short[2], SPEC, threads=2))


def test_a_python_problem_runs_locally_only_and_a_changed_structure_is_caught(short):
    python = replace(short[2], origin=None)
    with pytest.raises(ProblemError, match="built in Python.*local engine only"):
        run_campaign(python, {"runs": 2}, engine="dask", workers=1)
    assert run_campaign(python, {"runs": 2}).runs == 2
    job = campaign_job(short[2], {"runs": 2})
    rebuilt = replace(job, key="0" * 64, problem=None)       # as a worker gets it, naming another loop
    with pytest.raises(RuntimeError, match="rebuilt from its scenario compiles to loop"):
        prepared(rebuilt)


def test_a_real_scheduler_and_two_workers_give_the_same_runs_csv(short, local, cluster, tmp_path):
    out = tmp_path / "out"
    assert main(["campaign", "--scenario", str(short[0]), "--campaign", str(short[1]), "--out", str(out),
                 "--scheduler", cluster[0], "--no-figures"]) == 0
    assert (out / "runs.csv").read_text() == _csv(local)


def test_real_workers_rebuild_a_changed_problem_from_its_scenario(short, cluster):
    """Workers in other processes rebuild the problem from its scenario with the runtime values it
    was given after it was made (a heavier yaw inertia, a start off hover)."""
    changed = replace(short[2].with_parameters({"plant.Iz": 9e-3}), x0=[0.02] + [0.0] * 7)
    result = run_campaign(changed, SPEC, engine="dask", scheduler=cluster[0])
    assert _csv(result) == _csv(run_campaign(changed, SPEC, threads=2))
    assert _csv(result) != _csv(run_campaign(short[2], SPEC, threads=2))


def _in_flight(client, address: str) -> list:
    """The campaign tasks the scheduler has on the worker at ``address``."""
    return [k for k in client.processing().get(address, ()) if "nnbs-campaign" in str(k)]


def test_killing_a_worker_mid_campaign_still_gives_the_complete_identical_result(short, cluster):
    """A worker that holds chunks dies mid-campaign: Dask reruns them on the other worker and the
    result is complete and identical. The victim is frozen (SIGSTOP) before the campaign starts,
    so the scheduler hands it tasks that it cannot finish; it is killed once the other worker has
    sent results back, and the test asserts that it still held tasks then."""
    from distributed import Client, default_client
    spec = {**SPEC, "runs": 60, "chunk": 2}
    reference = run_campaign(short[2], spec, threads=2)
    victim = cluster[1][0]
    with Client(cluster[0], timeout="30s") as client:
        address = next(a for a, pid in client.run(os.getpid).items() if pid == victim.pid)
    killed = []

    def progress(done, total, seconds):
        if not killed and done >= 4:
            held = _in_flight(default_client(), address)      # the campaign's own client
            os.kill(victim.pid, signal.SIGKILL)
            killed.append((done, held))

    os.kill(victim.pid, signal.SIGSTOP)
    try:
        result = run_campaign(short[2], spec, engine="dask", scheduler=cluster[0], progress=progress)
    finally:
        if victim.poll() is None:                          # the next test's cluster revives it
            victim.kill()
    assert killed and killed[0][0] < 60 and victim.wait(10) == -signal.SIGKILL
    assert killed[0][1], "the victim held no campaign task when it was killed"
    assert cluster[1][1].poll() is None                # the other worker finished the campaign
    assert _csv(result) == _csv(reference)
