"""Worker threads that take the next task when they finish one (nnbs.sim.fast.workers), and the
batch's chunks on them: no worker waits for another, results stay those of one thread."""
from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

from nnbs.scenarios import load_problem
from nnbs.sim.fast import batch
from nnbs.sim.fast.batch import chunk_size
from nnbs.sim.fast.horizon import CompileOptions, compile_horizon
from nnbs.sim.fast.workers import on_workers


@pytest.fixture(scope="module")
def options(tmp_path_factory):
    return CompileOptions(cache_dir=tmp_path_factory.mktemp("nnbs-cache"))


def test_every_task_runs_once_and_worker_w_starts_with_task_w():
    seen: list[tuple[int, int]] = []
    first: dict[int, int] = {}
    lock = threading.Lock()

    def task(i: int, w: int) -> None:
        with lock:
            seen.append((i, w))
            first.setdefault(w, i)
    assert on_workers(25, 3, task) == 3
    assert sorted(i for i, _ in seen) == list(range(25))
    assert first == {0: 0, 1: 1, 2: 2}
    assert on_workers(0, 4, task) == 1 and on_workers(2, 8, task) == 2


def test_a_slow_worker_takes_fewer_tasks_and_nobody_waits_for_it():
    """Worker 1 is stuck in its first task until worker 0 has done every other one: worker 0
    takes all the rest (a fixed share per worker would have deadlocked here)."""
    rest_done = threading.Event()
    by: dict[int, list[int]] = {0: [], 1: []}

    def task(i: int, w: int) -> None:
        if w == 1:
            assert rest_done.wait(10)
        by[w].append(i)
        if w == 0 and len(by[0]) == 9:
            rest_done.set()
    on_workers(10, 2, task)
    assert by[1] == [1] and sorted(by[0]) == [0, *range(2, 10)]


def test_the_first_error_is_raised_after_every_worker_stopped():
    started: list[int] = []

    def task(i: int, w: int) -> None:
        started.append(i)
        if i == 3:
            raise KeyError("task 3")
    with pytest.raises(KeyError, match="task 3"):
        on_workers(1000, 2, task)
    assert len(started) < 1000


def test_chunks_are_a_multiple_of_the_lanes_and_several_per_worker():
    assert chunk_size(1000, 1, 4, 8_449_632) == 4                 # 16 MiB of output: 1 run, rounded up to the lanes
    assert chunk_size(1000, 2, 4, 1000) == 60                     # 1000 / (2 x 8), rounded down to the lanes
    assert chunk_size(1000, 1, 1, 1000) == batch.CHUNK_BYTES // 1000
    assert chunk_size(3, 2, 4, 1000) == 4


def test_a_batch_on_two_workers_equals_one_thread_and_reports_both(options):
    compiled = compile_horizon(replace(load_problem("paper"), T=0.05), options)
    problems = [replace(compiled.problem, x0=np.full(8, 0.001 * k)) for k in range(23)]
    one = compiled.run_batch(problems, 1, collect=lambda r: r.x.copy())
    two = compiled.run_batch(problems, 2, collect=lambda r: r.x.copy())
    stats = compiled.batch_stats
    assert all(np.array_equal(a, b) for a, b in zip(one, two))
    size = chunk_size(len(problems), 2, stats["lanes"], compiled.bytes_per_run)
    assert size == (2 if stats["lanes"] == 1 else stats["lanes"])             # 23 runs / (2 x 8), or a lane each
    assert stats["workers"] == 2 and stats["chunks"] == -(-len(problems) // size)
    assert sum(stats["c_thread_runs"]) == len(problems) and min(stats["c_thread_runs"]) > 0
