"""The CI switch ``NNBS_NO_SKIPS=1`` turns a skipped test into a failure (and only then)."""
import os
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def _run(tmp_path, no_skips: str | None) -> subprocess.CompletedProcess:
    (tmp_path / "test_inner.py").write_text(
        "import pytest\n\n"
        "def test_runs():\n    assert True\n\n"
        "@pytest.mark.skipif(True, reason='tool missing')\ndef test_marked():\n    pass\n\n"
        "def test_skips_inside():\n    pytest.skip('tool missing')\n")
    env = {k: v for k, v in os.environ.items() if k != "NNBS_NO_SKIPS"}
    env["PYTHONPATH"] = str(TESTS)
    if no_skips is not None:
        env["NNBS_NO_SKIPS"] = no_skips
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no_skips", "-p", "no:cacheprovider",
                           str(tmp_path / "test_inner.py")], cwd=tmp_path, env=env,
                          capture_output=True, text=True)


def test_skips_fail_only_with_the_switch(tmp_path):
    on = _run(tmp_path, "1")
    summary = on.stdout.strip().splitlines()[-1]
    assert on.returncode == 1 and "1 failed, 1 passed, 1 error" in summary, on.stdout
    assert "test_marked - skipped, but NNBS_NO_SKIPS=1" in on.stdout
    assert "test_skips_inside - skipped, but NNBS_NO_SKIPS=1" in on.stdout
    off = _run(tmp_path, None)
    assert off.returncode == 0 and "2 skipped" in off.stdout
