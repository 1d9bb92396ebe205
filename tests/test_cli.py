"""End-to-end: the ``nnbs`` command line on a short copy of the paper scenario."""
import json
import subprocess
import sys

import numpy as np
import pytest

from validation.scenarios.schema import scenario_path


def _nnbs(*args, cwd):
    return subprocess.run([sys.executable, "-m", "validation.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture()
def short_scenario(tmp_path):
    text = scenario_path("paper").read_text().replace("T = 20.0", "T = 3.0", 1)
    text = text.replace('name = "paper"', 'name = "short"', 1)
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def test_simulate_writes_metrics_trajectory_and_figures(short_scenario, tmp_path):
    proc = _nnbs("simulate", "--scenario", str(short_scenario), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    run = tmp_path / "out" / "short-sampled-1kHz"
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["T"] == 3.0
    assert set(metrics["channels"]) == {"z", "phi", "theta", "psi"}
    data = np.load(run / "trajectory.npz")
    assert data["x"].shape == (3001, 8) and data["w"].shape[1] == 160
    for fig in ("fig2_outputs", "fig3_errors", "fig4_inputs", "g_hat", "weights"):
        assert (run / f"{fig}.png").stat().st_size > 10_000
    assert "| short sampled (1 kHz) | ok | z |" in proc.stdout
    assert not list(run.glob("*.tmp*"))


def test_bad_scenario_file_is_rejected_before_any_work(short_scenario, tmp_path):
    bad = short_scenario.read_text().replace("h_l = 0.4", "h_l = -0.4", 1)
    short_scenario.write_text(bad)
    proc = _nnbs("simulate", "--scenario", str(short_scenario), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert proc.returncode == 2
    assert "channel[0] (z).deadzone.h_l" in proc.stderr and "> 0" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_unknown_scenario_name_lists_the_shipped_ones(tmp_path):
    proc = _nnbs("simulate", "--scenario", "nope", cwd=tmp_path)
    assert proc.returncode == 2 and "paper" in proc.stderr


def test_cli_choices_match_the_library():
    """The CLI keeps a few choice lists itself (so ``--help`` imports no CasADi); they must equal
    the library's."""
    from codegen.options import FORMULATIONS
    from symbolic.linearize import DEADZONE_SLOPES
    from validation.cli import analyze, codegen
    assert tuple(codegen.FORMULATIONS) == tuple(FORMULATIONS)
    assert tuple(analyze.DEADZONE_SLOPES) == tuple(DEADZONE_SLOPES)
