"""Shared fixtures: the "paper" scenario and problem, its generated and compiled C controller, a
user's two-chain plugin plant (``tests/plants/two_chain.py``), an ``os.replace`` that fails on
cue and a real Dask cluster. The test folders mirror the packages."""
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

if os.environ.get("PYTEST_XDIST_WORKER"):
    # Each xdist worker already has a core: OpenBLAS threads of its own (numpy's and scipy's
    # linear algebra, e.g. the analysis's eigenvalues) would only spin against the other
    # workers, 10x slower under load. Set before numpy is imported; the subprocesses inherit it.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest
from constants import C_NAMES, TWO_CHAIN_PLUGIN, TWO_CHAIN_SCENARIO

from nnbs.codegen.binding import load
from nnbs.codegen.build import build
from nnbs.checks.loop import generate_variant
from nnbs.scenarios.build import build_problem
from nnbs.scenarios.schema import load_scenario

#: NNBS_NO_SKIPS=1 (CI) turns every skip into a failure (tests/no_skips.py).
pytest_plugins = ["no_skips"]


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items):
    """Every test module is one ``xdist_group`` (README's test command runs ``--dist loadgroup``):
    all of a module's tests run on one xdist worker, so its module-scoped fixtures (a tuning
    study, a Dask cluster, a bench report) are built once instead of once per worker."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))




@pytest.fixture(scope="session")
def scenario():
    """The shipped "paper" scenario."""
    return load_scenario("paper")


@pytest.fixture(scope="session")
def problem(scenario):
    """The "paper" problem (plant, controller, reference, initial weights)."""
    return build_problem(scenario)


@pytest.fixture(scope="session")
def two_chain():
    """The two-chain problem of ``two_chain.toml``, its model from ``two_chain.py``."""
    from nnbs.scenarios import load_plugin, load_problem
    return load_problem(TWO_CHAIN_SCENARIO, load_plugin(TWO_CHAIN_PLUGIN))


@pytest.fixture(scope="session")
def sources(problem, tmp_path_factory):
    """{real: folder of freshly generated C sources of the "paper" controller} (tests that
    change sources copy them first)."""
    root = tmp_path_factory.mktemp("src")
    return {real: generate_variant(problem, root / real, real)[0].parent for real in ("double", "float")}


@pytest.fixture(scope="session")
def libraries(sources, tmp_path_factory):
    """{real: the shared library built from :func:`sources`}, built once per session."""
    root = tmp_path_factory.mktemp("lib")
    return {real: build(sources[real], C_NAMES[real], root / real) for real in ("double", "float")}


@pytest.fixture(scope="module")
def compiled(libraries):
    """{real: a C controller loaded from :func:`libraries`}: its own instance (state) per module."""
    return {real: load(lib, C_NAMES[real]) for real, lib in libraries.items()}


@pytest.fixture()
def failing_replace(monkeypatch):
    """``fail_at(n)``: make the n-th following ``os.replace`` call (1-based) raise ENOSPC;
    every other call goes through."""
    real_replace, calls = os.replace, []

    def fail_at(n: int) -> None:
        def replace(src, dst):
            calls.append(dst)
            if len(calls) == n:
                raise OSError(28, "No space left on device (injected)")
            return real_replace(src, dst)
        monkeypatch.setattr(os, "replace", replace)

    yield fail_at
    monkeypatch.setattr(os, "replace", real_replace)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


class _Cluster:
    """A real ``dask scheduler`` and ``dask worker`` processes (no nanny, one thread each) on
    127.0.0.1, their output in ``log``."""

    def __init__(self, folder: Path, workers: int = 2):
        self.dask, self.folder = str(Path(sys.executable).with_name("dask")), folder
        port = _free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        self.log = open(folder / "dask.log", "w")
        self.scheduler = self._start("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")
        self.workers: list[subprocess.Popen] = []
        self.size = workers
        try:
            self.revive()
        except BaseException:
            self.stop()
            raise

    def _start(self, *args: str) -> subprocess.Popen:
        return subprocess.Popen([self.dask, *args], stdout=self.log, stderr=self.log, cwd=self.folder)

    def revive(self) -> None:
        """Replace the workers that have exited (a test killed one) and wait until all are up."""
        from distributed import Client
        self.workers = [w for w in self.workers if w.poll() is None]
        while len(self.workers) < self.size:
            self.workers.append(self._start("worker", self.address, "--nthreads", "1", "--no-nanny",
                                            "--host", "127.0.0.1", "--no-dashboard"))
        pids, deadline = {w.pid for w in self.workers}, time.monotonic() + 60
        with Client(self.address, timeout="30s") as client:
            # until the scheduler has exactly these workers (a killed one is gone, new ones are in)
            while len(client.scheduler_info()["workers"]) != self.size or set(client.run(os.getpid).values()) != pids:
                assert time.monotonic() < deadline, f"Dask workers did not come up: {self.folder / 'dask.log'}"
                time.sleep(0.1)

    def stop(self) -> None:
        for proc in [*reversed(self.workers), self.scheduler]:
            _stop(proc)
        self.log.close()


@pytest.fixture(scope="session")
def _dask_cluster(tmp_path_factory):
    """One cluster per test process (every test module runs on one xdist worker: its start-up,
    about 15 CPU s, is paid once, not per test)."""
    cluster = _Cluster(tmp_path_factory.mktemp("dask"))
    try:
        yield cluster
    finally:
        cluster.stop()


@pytest.fixture()
def cluster(_dask_cluster):
    """``(address, worker processes)`` of a real Dask scheduler with two live workers (a worker
    that an earlier test killed is replaced first)."""
    _dask_cluster.revive()
    return _dask_cluster.address, list(_dask_cluster.workers)
