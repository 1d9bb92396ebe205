"""pytest plugin: with ``NNBS_NO_SKIPS=1`` (set by ``.ci/run``) a skipped test fails. CI installs
every tool a test can skip on (toolchains, QEMU, valgrind, cppcheck, RotorPy), so a skip there
means a check silently did not run. Loaded by ``conftest.py``."""
import os

import pytest


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With ``NNBS_NO_SKIPS=1`` (set by ``.ci/run``) a skipped test fails: CI installs every
    tool a test can skip on (toolchains, QEMU, valgrind, cppcheck, RotorPy), so a skip there means
    a check silently did not run."""
    outcome = yield
    report = outcome.get_result()
    if report.skipped and os.environ.get("NNBS_NO_SKIPS") == "1" and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = f"skipped, but NNBS_NO_SKIPS=1 (CI must run every test): {reason}"
