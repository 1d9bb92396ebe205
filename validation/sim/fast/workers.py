"""Tasks on a few worker threads that each take the next task when they finish one.

The workers of a batch (:func:`nnbs.sim.fast.batch.run_batch`) and of a campaign's chunks
(:func:`nnbs.campaign.job.run_chunks`) spend their time in single-threaded C calls that release
the GIL; none waits for another between tasks, so a core that runs faster takes more of them
(docs/guides/performance.md, "Both cores").
"""
from __future__ import annotations

import threading
from typing import Callable

__all__ = ["on_workers"]


def on_workers(tasks: int, workers: int, task: Callable[[int, int], None]) -> int:
    """Call ``task(i, w)`` once for every ``i`` in ``range(tasks)``, on ``w`` in
    ``range(workers)``: this thread is worker 0, the others are Python threads. Worker ``w``
    starts with task ``w``, then each takes the next task not yet taken. After a task raises, no
    worker starts another; the first exception is raised here once all have stopped.

    Parameters
    ----------
    tasks : int
        Number of tasks.
    workers : int
        Threads at most (>= 1; no more than ``tasks`` are started).
    task : callable
        ``task(i, w)``: task index, worker index.

    Returns
    -------
    int
        The workers used.
    """
    workers = max(1, min(int(workers), tasks))
    lock = threading.Lock()
    taken = [workers - 1]
    failed: list[BaseException] = []

    def work(w: int) -> None:
        i = w
        try:
            while i < tasks and not failed:
                task(i, w)
                with lock:
                    taken[0] += 1
                    i = taken[0]
        except BaseException as exc:      # re-raised in the caller's thread below
            failed.append(exc)

    pool = [threading.Thread(target=work, args=(w,), name=f"nnbs-worker-{w}", daemon=True)
            for w in range(1, workers)]
    for thread in pool:
        thread.start()
    work(0)
    for thread in pool:
        thread.join()
    if failed:
        raise failed[0]
    return workers
