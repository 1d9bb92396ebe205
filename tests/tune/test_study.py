"""A tiny study end to end: its objectives are those of the campaign of each candidate, its
constraint values those of README "Analysis"; the same trials.csv locally, on Dask (a real
scheduler with two workers, and the embedded cluster) and after Ctrl-C and --resume; the
outputs (tuned.toml, report, figures) describe the picked trial; a user plugin plant tunes too."""
import csv
import io
import json
import os
import signal
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nnbs.campaign import load_campaign, run_campaign
from nnbs.cli.main import main
from nnbs.scenarios import load_problem
from nnbs.sim import simulate_sampled

PLANTS = Path(__file__).parents[1] / "plants"


def _cli(short, out: Path, *extra: str) -> list[str]:
    return ["tune", "--scenario", str(short[0]), "--campaign", str(short[1]), "--tune", str(short[2]),
            "--out", str(out), "--threads", "2", *extra]


@pytest.fixture(scope="module")
def reference(short, tmp_path_factory):
    """The study run locally from the command line: its output folder."""
    out = tmp_path_factory.mktemp("reference")
    assert main(_cli(short, out, "--quiet")) == 0
    return out


def _rows(out: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO((out / "trials.csv").read_text())))


def _edited(short, tmp_path: Path, fields: dict[tuple[str, str], list[float]]) -> Path:
    """A copy of the short scenario file with whole per-step lists replaced, by plain text edits
    of its [[channel]] tables (an independent way to the candidate's scenario)."""
    text = short[0].read_text()
    parts = text.split("[[channel]]")
    names = [p.split('name = "')[1].split('"')[0] for p in parts[1:]]
    for (channel, key), values in fields.items():
        k = 1 + names.index(channel)
        lines = parts[k].splitlines(keepends=True)
        i = next(n for n, line in enumerate(lines) if line.startswith(f"{key} = "))
        lines[i] = f"{key} = {[float(v) for v in values]!r}\n"
        parts[k] = "".join(lines)
    path = tmp_path / "edited.toml"
    path.write_text("[[channel]]".join(parts))
    return path


def test_every_trial_has_the_objectives_of_its_own_campaign(short, reference, tmp_path):
    rows = _rows(reference)
    assert [r["trial"] for r in rows] == ["0", "1", "2", "3"] and {r["state"] for r in rows} == {"COMPLETE"}
    problem = short[3]
    sc = problem.origin.scenario
    spec = load_campaign(short[1])
    for row in rows[:2]:
        factor, xi = float(row["channel.*.g_min[1]"]), float(row["channel.*.xi[1]"])
        fields = {}
        for ch in sc["channel"]:
            g = ch["g_min"][1] * factor
            fields[(ch["name"], "g_min")] = [ch["g_min"][0], g]
            fields[(ch["name"], "xi")] = [ch["xi"][0], xi]
            fields[(ch["name"], "w0_bias")] = [ch["w0_bias"][0], ch["w0_bias"][1] * factor]
            fields[(ch["name"], "v0_bias")] = [ch["v0_bias"][0], ch["v0_bias"][1] * factor]
        campaign = run_campaign(load_problem(_edited(short, tmp_path, fields)), spec, threads=2)
        s = campaign.summary()
        assert float(row["success"]) == s["success_rate"]
        for c in problem.channel_names:
            assert float(row[f"rmse_p90.{c}"]) == s["channels"][c]["rmse"]["p90"]
            peak = [float(r[campaign.header().index(f"peak_u.{c}")]) for r in campaign.rows()]
            assert float(row[f"peak_u_p99.{c}"]) == np.percentile(peak, 99)


def test_the_constraints_are_the_linear_figures_of_readme_analysis(reference):
    report = json.loads((reference / "report.json").read_text())
    check = report["study"]["scenario_gains"]["check"]      # "paper"'s gains, README "Analysis"
    assert check["spectral_radius"] == pytest.approx(0.9842, abs=5e-5)
    assert check["rho"]["theta.2"] == pytest.approx(1.57, abs=5e-3) and check["worst_step"] == "theta.2"
    for row in _rows(reference):
        feasible = float(row["spectral_radius"]) <= 0.99 and float(row["rho_max"]) < 1.0
        assert row["feasible"] == str(feasible).lower()
    assert report["held_out"]["scenario"]["linear"]["rho_max"] == check["rho_max"]


def test_the_outputs_describe_the_picked_trial(short, reference):
    report = json.loads((reference / "report.json").read_text())
    chosen = report["chosen"]
    assert {p.name for p in reference.iterdir()} >= {"study.db", "tuned.toml", "trials.csv", "report.md",
                                                    "report.json", "pareto.png", "history.png", "nominal.png"}
    tuned = load_problem(reference / "tuned.toml")
    assert tuned.name == "short-tuned" or tuned.name.endswith("-tuned")
    got = {f"channel.{c.name}.g_min[1]": c.g_min[1] for c in tuned.controller.chains}
    want = {g["field"]: g["tuned"] for g in chosen["gains"] if ".g_min[" in g["field"]}
    assert got == want
    # the held-out figures are those of a campaign of tuned.toml with the held-out seed
    held = replace(load_campaign(short[1]), seed=6)
    again = run_campaign(tuned, held, threads=2).summary()
    assert report["held_out"]["tuned"]["success"] == again["success_rate"]
    for c in short[3].channel_names:
        assert report["held_out"]["tuned"]["channels"][c]["p90"] == again["channels"][c]["rmse"]["p90"]
    # the nominal run of tuned.toml is the one reported
    run = simulate_sampled(tuned)
    for c in short[3].channel_names:
        assert report["nominal"]["tuned"]["channels"][c]["rmse"] == run.metrics()["channels"][c]["rmse"]
    text = (reference / "report.md").read_text()
    assert f"Picked: trial {chosen['trial']}" in text and "| runs finished |" in text
    assert (reference / "tuned.toml").read_text().startswith('# nnbs scenario "')


def test_no_candidate_compiles_after_the_first_loop(short, reference, tmp_path, monkeypatch):
    """With a fresh disk cache and none in memory, the whole study (the scenario's gains and four
    candidates), the held-out campaigns of both designs and their nominal runs compile one loop:
    the candidates' gains are runtime inputs of it, and the study's trials are the reference's."""
    from nnbs.campaign import job as campaign_job
    from nnbs.sim.fast import cache, horizon
    from nnbs.tune import tune

    monkeypatch.setenv("NNBS_CACHE", str(tmp_path / "fresh"))
    for module, name in ((cache, "_LIBRARIES"), (cache, "_SYMBOLIC"), (horizon, "_HORIZONS"),
                         (campaign_job, "_PREPARED")):
        monkeypatch.setattr(module, name, {})
    before = cache.COMPILE_COUNT[0]
    result = tune(short[3], short[1], short[2], tmp_path / "study.db", threads=2)
    assert cache.COMPILE_COUNT[0] - before == 1
    assert len(list((tmp_path / "fresh").rglob("*.so"))) == 1
    assert len({tuple(t.params.values()) for t in result.study.trials}) > 1
    assert result.trials_csv() == (reference / "trials.csv").read_text()        # (save() is tested below)


@pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")   # PartialFixedSampler
def test_a_repeated_trial_runs_no_campaign_and_is_told_the_first_ones_values(short, tmp_path, monkeypatch):
    """A sampler that asks the same parameters every time: the study evaluates the scenario's
    gains and one candidate, and its four trials carry that candidate's values."""
    import optuna
    from nnbs.tune import study as study_module
    from nnbs.tune import tune

    fixed = {"channel.*.g_min[1]": 2.0, "channel.*.xi[1]": 0.2}
    monkeypatch.setattr(study_module, "_sampler", lambda spec, asked: optuna.samplers.PartialFixedSampler(
        fixed, optuna.samplers.RandomSampler(seed=asked)))
    evaluated = []

    def counting(job, candidates, engine, lanes=False):
        evaluated.append(list(candidates))
        return real(job, candidates, engine, lanes)
    real = study_module.evaluate
    monkeypatch.setattr(study_module, "evaluate", counting)
    trials = tune(short[3], short[1], short[2], tmp_path / "study.db", threads=2).study.trials
    assert [len(c) for c in evaluated] == [1, 1, 0]        # the scenario's gains; batch 1: one new; batch 2: none
    assert evaluated[0] == [{}] and evaluated[1][0]
    assert len(trials) == 4 and all(t.params == fixed and t.state == "COMPLETE" for t in trials)
    assert len({tuple(t.values) for t in trials}) == 1


def test_the_lanes_library_gives_the_same_metrics_per_candidate(short):
    """A study long enough for the lanes library runs its candidates there (16 runs per call, 4
    lanes on each of 2 threads): the same metrics bit for bit as one run at a time per thread
    (chunks of 3 runs), and each candidate's as its problem with the gains built in."""
    from nnbs.campaign import campaign_job
    from nnbs.campaign.job import prepared
    from nnbs.tune.engine import BatchEngine
    from nnbs.tune.evaluate import evaluate

    problem, spec = short[3], load_campaign(short[1])
    candidates = [{}, {"channel.theta.g_min[1]": 8.0, "channel.theta.w0_bias[1]": 8.0, "channel.z.xi[1]": 2.0}]
    wide, narrow = (campaign_job(problem, replace(spec, runs=16, chunk=chunk)) for chunk in (16, 3))
    with BatchEngine("local", threads=2) as engine:
        lanes, one = evaluate(wide, candidates, engine, lanes=True), evaluate(narrow, candidates, engine)
    assert prepared(wide).horizon.prepare_lanes(compile=False) > 1
    assert np.array_equal(one, lanes, equal_nan=True) and not np.array_equal(one[0], one[1], equal_nan=True)
    built = run_campaign(problem.with_gains(candidates[1]), replace(spec, runs=16), threads=1).metrics
    assert np.array_equal(lanes[1], built, equal_nan=True)


@pytest.mark.parametrize("where", ["scheduler", "embedded"])
def test_a_dask_cluster_gives_the_same_trials_csv(short, reference, cluster, tmp_path, where):
    """A real scheduler with two workers, and the embedded LocalCluster of --dask."""
    out = tmp_path / "dask"
    engine = ("--scheduler", cluster[0]) if where == "scheduler" else ("--dask", "--workers", "2")
    assert main(_cli(short, out, "--quiet", *engine, "--no-figures")) == 0
    assert (out / "trials.csv").read_text() == (reference / "trials.csv").read_text()
    assert _held_out(out) == _held_out(reference)
    assert not list(out.glob("*.png")) and (out / "tuned.toml").read_bytes() == (reference / "tuned.toml").read_bytes()


def _held_out(out: Path) -> dict:
    """report.json's held-out comparison without its wall times."""
    held = json.loads((out / "report.json").read_text())["held_out"]
    return {k: {f: v for f, v in side.items() if f != "wall_time"} for k, side in held.items()}


def _told(db: Path) -> int:
    import optuna
    storage = optuna.storages.RDBStorage(f"sqlite:///{db}")
    study = optuna.load_study(study_name="nnbs-tune", storage=storage)
    return sum(t.state.name == "COMPLETE" for t in study.get_trials(deepcopy=False))


def test_ctrl_c_then_resume_gives_the_same_study(short, reference, tmp_path):
    """A real SIGINT once the first batch is told: exit 130, no output but the study; --resume
    finishes it with the trials of the uninterrupted study. The signal follows the progress line
    of the first batch (read as it is printed: polling the database lagged under load, and the
    second batch could be told before the signal came)."""
    out = tmp_path / "resumed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "nnbs.cli", *_cli(short, out)], env=env,
                            stderr=subprocess.PIPE, text=True)
    try:
        seen = []
        for line in proc.stderr:
            seen.append(line)
            if line.startswith("nnbs tune: 2/4 trials"):
                break
        assert proc.poll() is None, "".join(seen)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(120) == 130
        assert "nnbs tune: interrupted" in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    told = _told(out / "study.db")
    assert 2 <= told < 4 and not (out / "trials.csv").exists()
    assert main(_cli(short, out, "--quiet", "--resume", "--no-figures")) == 0
    assert (out / "trials.csv").read_text() == (reference / "trials.csv").read_text()
    assert json.loads((out / "report.json").read_text())["study"]["resumed_from"] == told


def test_a_user_plugin_plant_tunes(tmp_path, capsys):
    tune_file = tmp_path / "tune.toml"
    tune_file.write_text('[tune]\ntrials = 2\nbatch = 2\nruns = 3\nhorizon = 2.5\n[tune.gains]\n'
                         '"channel.y.g_min[2]" = { log = [0.5, 4.0] }\n"channel.y.K[0]" = { linear = [1.0, 3.0] }\n')
    campaign = tmp_path / "campaign.toml"
    campaign.write_text('[campaign]\nruns = 3\nseed = 2\n[campaign.vary]\n"plant.a" = { scale = [0.8, 1.2] }\n')
    out = tmp_path / "out"
    assert main(["tune", "--scenario", str(PLANTS / "third_order.toml"), "--plugin", str(PLANTS / "third_order.py"),
                 "--campaign", str(campaign), "--tune", str(tune_file), "--out", str(out), "--quiet"]) == 0
    assert "| runs finished | " in capsys.readouterr().out
    rows = _rows(out)
    assert len(rows) == 2 and all(0.5 <= float(r["channel.y.g_min[2]"]) <= 4.0 for r in rows)
    tuned = load_problem(out / "tuned.toml", plugins=[PLANTS / "third_order.py"])
    report = json.loads((out / "report.json").read_text())
    assert tuned.controller.chains[0].g_min[2] == [g["tuned"] for g in report["chosen"]["gains"]
                                                   if g["field"] == "channel.y.g_min[2]"][0]


def test_the_python_api_returns_a_result_that_plots_and_saves(tmp_path):
    import matplotlib.figure

    from nnbs.tune import TuneResult, tune
    from nnbs.tune.result import FIGURES

    tune_file = tmp_path / "tune.toml"
    tune_file.write_text('[tune]\ntrials = 2\nbatch = 2\nruns = 2\nhorizon = 2.5\n[tune.gains]\n'
                         '"channel.y.K[0]" = { linear = [1.0, 3.0] }\n')
    campaign = tmp_path / "campaign.toml"
    campaign.write_text('[campaign]\nruns = 2\nseed = 2\n[campaign.vary]\n"plant.a" = { scale = [0.8, 1.2] }\n')
    problem = load_problem(PLANTS / "third_order.toml", plugins=[PLANTS / "third_order.py"])
    result = tune(problem, campaign, tune_file, tmp_path / "study.db", threads=2)
    assert isinstance(result, TuneResult)
    figures = result.plot()
    assert list(figures) == list(FIGURES)
    assert all(isinstance(f, matplotlib.figure.Figure) for f in figures.values())
    assert not (tmp_path / "out").exists()                      # plot() writes nothing
    written = result.save(tmp_path / "out")
    assert {p.name for p in written} == {"tuned.toml", "trials.csv", "report.md", "report.json", *FIGURES}
    assert json.loads((tmp_path / "out" / "report.json").read_text()) == json.loads(json.dumps(result.to_dict()))
    assert (tmp_path / "out" / "report.md").read_text() == result.summary()
    assert all((tmp_path / "out" / f).read_bytes().startswith(b"\x89PNG") for f in FIGURES)
