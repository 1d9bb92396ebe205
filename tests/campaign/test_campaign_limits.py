"""A campaign's size has the run-size limits' upper bound (the spec and --runs), and a scheduler
nobody answers at fails at once with one line instead of 20 s of retries and an internal error."""
from __future__ import annotations

import socket

import pytest

from nnbs.campaign.engines import DaskEngine, EngineError
from nnbs.campaign.spec import CampaignError, parse_campaign
from nnbs.cli.main import main
from nnbs.limits import MAX_CAMPAIGN_RUNS, MAX_OUTPUT_BYTES, campaign_size_problem


def test_runs_have_an_upper_bound(capsys):
    with pytest.raises(CampaignError, match=r"campaign.runs = 1000000000: must be an integer >= 1 and <= 1e\+07"):
        parse_campaign({"runs": 1_000_000_000})
    assert parse_campaign({"runs": MAX_CAMPAIGN_RUNS}).runs == MAX_CAMPAIGN_RUNS
    with pytest.raises(SystemExit) as caught:
        main(["campaign", "--scenario", "paper", "--campaign", "paper-robustness", "--runs", "1000000000",
              "--out", "unused"])
    assert caught.value.code == 2 and "--runs: '1000000000': must be an integer >= 1 and <= 1e+07" in capsys.readouterr().err


def test_results_memory_is_bounded():
    assert campaign_size_problem(MAX_CAMPAIGN_RUNS, 20) is None
    columns = MAX_OUTPUT_BYTES // (MAX_CAMPAIGN_RUNS * 8 * 4) + 1
    assert "take about" in campaign_size_problem(MAX_CAMPAIGN_RUNS, columns)


def _closed_port() -> int:
    with socket.socket() as s:                       # a port nothing listens on once closed
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_closed_scheduler_port_is_refused_at_once(capsys, tmp_path):
    port = _closed_port()
    with pytest.raises(EngineError, match=rf"--scheduler tcp://127.0.0.1:{port}: no Dask scheduler answers "
                                          r"there \(Connection refused\)"):
        DaskEngine(scheduler=f"tcp://127.0.0.1:{port}")
    code = main(["campaign", "--scenario", "paper", "--campaign", "paper-robustness", "--runs", "10",
                 "--out", str(tmp_path / "c"), "--scheduler", f"tcp://127.0.0.1:{port}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err[-1].startswith("nnbs campaign: error: --scheduler") and "internal error" not in err[-1]
    assert not (tmp_path / "c" / "runs.csv").exists()

