"""``nnbs bench``: every row of :mod:`nnbs.bench.rows` measured in one run, each in its own Python
process, so that its peak memory is that process's peak resident set size
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``, which includes the interpreter and imports:
compare with the ``imports`` row). Timings are wall-clock on a shared machine; compare ratios,
not absolute figures. :mod:`nnbs.bench.report` formats the result.
"""
from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Sequence

from .rows import ROWS, BenchConfig

__all__ = ["ROW_COMMAND", "run_bench", "run_row"]

#: The program that measures one row in a fresh process and prints it as one JSON line (the
#: row entry of ``nnbs.cli.bench``); the row's name and the configuration as JSON follow.
ROW_COMMAND = (sys.executable, "-m", "nnbs.cli.bench")


def run_row(name: str, cfg: BenchConfig, command: Sequence[str] = ROW_COMMAND) -> dict:
    """One row measured in a fresh process (its peak RSS is that process's).

    Parameters
    ----------
    name : str
        A key of :data:`nnbs.bench.rows.ROWS`.
    cfg : BenchConfig
    command : sequence of str
        The row program (:data:`ROW_COMMAND`); the name and ``cfg`` as JSON are appended.

    Returns
    -------
    dict
        The row; a process that fails gives ``{"missing": its last line of stderr}``.
    """
    cmd = [*command, name, json.dumps(asdict(cfg))]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode:
        return {"missing": f"row process failed: {proc.stderr.strip().splitlines()[-1:]}"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_bench(cfg: BenchConfig, rows: tuple[str, ...] = tuple(ROWS),
              progress: Callable[[str], None] = lambda s: None) -> dict:
    """Every row of ``rows`` measured under ``cfg``.

    Parameters
    ----------
    cfg : BenchConfig
    rows : tuple of str
        Names of :data:`nnbs.bench.rows.ROWS` (default all), each run by :func:`run_row`.
    progress : callable
        Told each row's name before it runs.

    Returns
    -------
    dict
        ``{"config", "machine", "casadi", "rows": {name: row}, "bench_wall_s"}`` (JSON-ready;
        :func:`nnbs.bench.report.format_table` turns it into the table).
    """
    start = time.perf_counter()
    results = {}
    for name in rows:
        progress(name)
        results[name] = run_row(name, cfg)
    import casadi
    return {"config": asdict(cfg), "machine": _machine(), "casadi": casadi.__version__,
            "rows": results, "bench_wall_s": time.perf_counter() - start}


def _machine() -> dict:
    """CPU model, cores, Python, system and host compiler of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "system": platform.platform(), "cc": shutil.which(os.environ.get("CC", "gcc"))}
