"""nnbs.campaign.throughput: every engine row carries its measurement conditions (wall time with
the engine's start-up, CPU seconds of the process and its workers, load average before and after),
the ratios come from the rows, and a row measured above the core count marks the result."""
from __future__ import annotations

from contextlib import nullcontext
from types import SimpleNamespace

import pytest

from nnbs.bench.load import Conditions
from nnbs.campaign import throughput
from nnbs.campaign.throughput import ThroughputResult, ThroughputRow


def test_rows_measure_every_engine_with_its_conditions(monkeypatch):
    calls = []

    def fake_campaign(problem, spec, **kw):
        calls.append(kw)
        return SimpleNamespace(runs=10)
    monkeypatch.setattr(throughput, "run_campaign", fake_campaign)
    monkeypatch.setattr(throughput, "campaign_spec", lambda spec: spec)
    result = throughput.measure_throughput("problem", {"runs": 10}, threads=2, workers=3)
    assert calls == [{"engine": "local", "threads": 1}, {"engine": "local", "threads": 2},
                     {"engine": "dask", "workers": 1}, {"engine": "dask", "workers": 3}]
    assert [r.engine for r in result.rows] == ["local x1", "local x2", "dask x1", "dask x3"]
    for row in result.rows:
        assert row.conditions.wall_s > 0 and row.conditions.cpu_s >= 0 and row.runs == 10
        assert f"({row.conditions.describe()})" in row.line() and "runs/s" in row.line()
        assert row.to_dict()["rounds"][0]["load_before"] == row.conditions.load_before


def test_rounds_alternate_their_order_and_each_row_reports_its_median(monkeypatch):
    """Three rounds run the four rows forwards, backwards, forwards; each row's figure is its
    median round, and every round is printed and saved."""
    calls = []

    def fake_campaign(problem, spec, **kw):
        calls.append(tuple(kw.values()))
        return SimpleNamespace(runs=10)
    walls = iter([4.0, 2.0, 8.0, 5.0,  5.0, 9.0, 3.0, 1.0,  6.0, 2.5, 7.0, 4.5])

    class FakeProbe:
        def __init__(self):
            self.conditions = Conditions(next(walls), 1.0, 0.5, 0.5, 2, 0.0)
    monkeypatch.setattr(throughput, "measuring", lambda: nullcontext(FakeProbe()))
    monkeypatch.setattr(throughput, "run_campaign", fake_campaign)
    monkeypatch.setattr(throughput, "campaign_spec", lambda spec: spec)
    printed = []
    result = throughput.measure_throughput("problem", {"runs": 10}, threads=2, workers=2, rounds=3,
                                           progress=printed.append)
    forwards = [("local", 1), ("local", 2), ("dask", 1), ("dask", 2)]
    assert calls == forwards + forwards[::-1] + forwards
    # rows' rounds: local x1 4, 1, 6; local x2 2, 3, 2.5; dask x1 8, 9, 7; dask x2 5, 5, 4.5
    assert [row.seconds for row in result.rows] == [4.0, 2.5, 8.0, 5.0]
    assert [len(row.to_dict()["rounds"]) for row in result.rows] == [3] * 4
    assert result.local_speedup == pytest.approx(4.0 / 2.5) and result.dask_speedup == pytest.approx(8.0 / 5.0)
    assert "median of 3 rounds: 4.00, 1.00, 6.00 s" in result.rows[0].line()
    assert sorted(row.engine for row in printed) == sorted(row.engine for row in result.rows)
    with pytest.raises(ValueError, match="rounds = 0: must be >= 1"):
        throughput.measure_throughput("problem", {"runs": 10}, rounds=0)


def _row(engine: str, seconds: float, load: float) -> ThroughputRow:
    return ThroughputRow(engine, 1000, (Conditions(seconds, 2 * seconds, load, load, 2, 0.0),))


@pytest.mark.parametrize("load, loaded", [(0.5, False), (2.5, True)])
def test_ratios_and_the_load_mark(load, loaded):
    result = ThroughputResult((_row("local x1", 19.0, 0.5), _row("local x2", 10.0, 0.5), _row("dask x1", 20.0, 0.5),
                               _row("dask x2", 11.0, load)), 2, 2)
    assert result.local_speedup == pytest.approx(19 / 10)
    assert result.dask_speedup == pytest.approx(20 / 11) and result.dask_overhead_vs_local == pytest.approx(1 - 10 / 11)
    assert result.loaded is loaded and result.to_dict()["loaded"] is loaded
    assert result.summary().splitlines()[-1].endswith("contention, not capacity") is loaded
    assert result.summary().splitlines()[-1].startswith("local x2 / local x1 = 1.90; Dask x2 / Dask x1 = 1.82; "
                                                         "Dask x2 overhead against local x2 = +9.1 %")


def test_dask_tasks_split_chunks_evenly_and_cover_every_run():
    """Tasks of at most runs / (threads x 8) runs, in run order, every run once, none across a
    chunk's end; those that reach into the last 2 x 4 x 16 runs are split into 16-run tasks."""
    from nnbs.campaign.engines import TASK_RUNS, split_tasks
    chunks = [(0, 250), (250, 500), (500, 750), (750, 1000)]
    tasks = split_tasks(chunks, 2)
    assert [k for _, a, b in tasks for k in range(a, b)] == list(range(1000))
    assert all(c[0] <= a < b <= c[1] for c, a, b in tasks)
    # chunk 750-1000 in 63-run tasks: 750-813 has 187 runs after it, 813-876 only 124 (< 128)
    assert [(a, b) for _, a, b in tasks if b <= 813] == [(a, min(a + 63, c)) for c in (250, 500, 750)
                                                         for a in range(c - 250, c, 63)] + [(750, 813)]
    assert [(a, b) for _, a, b in tasks if a >= 813] == [(j, min(j + 16, b)) for a, b in [(813, 876), (876, 939),
                                                                                          (939, 1000)]
                                                         for j in range(a, b, 16)]
    big = split_tasks([(a, a + 250) for a in range(0, 10000, 250)], 2)
    assert [(a, b) for _, a, b in big][:39] == [(a, a + 250) for a in range(0, 9750, 250)]    # chunks as they are
    assert [b - a for _, a, b in big][39:] == [16] * 15 + [10]
    assert {b - a for _, a, b in split_tasks([(0, 40)], 2)} == {TASK_RUNS, 40 - 2 * TASK_RUNS}


def test_the_one_worker_row_runs_on_one_core(monkeypatch):
    """The one-thread and one-worker rows are confined to one CPU (the worker's noise thread and
    the scheduler beside it made it use more than one), the others have every CPU; all come back
    after."""
    import os
    allowed = os.sched_getaffinity(0)
    seen = []

    def fake_campaign(problem, spec, **kw):
        seen.append(len(os.sched_getaffinity(0)))
        return SimpleNamespace(runs=10)
    monkeypatch.setattr(throughput, "run_campaign", fake_campaign)
    monkeypatch.setattr(throughput, "campaign_spec", lambda spec: spec)
    result = throughput.measure_throughput("problem", {"runs": 10}, threads=2, workers=2)
    one = 1 if len(allowed) > 1 else None
    assert seen == [1, len(allowed), 1, len(allowed)] and os.sched_getaffinity(0) == allowed
    assert [row.cores for row in result.rows] == [one, None, one, None]
    assert ("dask x1 on 1 core:" in result.rows[2].line()) is (one == 1)
    assert ("local x2 / local x1 (on 1 core) =" in result.summary()) is (one == 1)
    assert ("Dask x2 / Dask x1 (on 1 core) =" in result.summary()) is (one == 1)
    with throughput.on_cores(None) as confined:
        assert confined is None and os.sched_getaffinity(0) == allowed
