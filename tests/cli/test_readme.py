"""The README's commands and the Python examples of the guides (docs/guides/) stay true."""
import re
import subprocess
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"
GUIDES = README.parent / "docs" / "guides"


def _blocks(lang: str, page: Path = README) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", page.read_text(), flags=re.S)


def test_readme_starts_with_the_two_commands():
    bash = _blocks("bash")
    assert bash[0].strip().endswith("pip install -e . && nnbs demo")
    assert bash[1].strip().endswith('pip install -e ".[test]" && python -m pytest -q -n auto --dist loadgroup')
    ci = (README.parent / ".ci" / "run").read_text()
    # CI runs the README's second bash block verbatim: the line it extracts is that block
    extract = re.search(r"test_command=\$\((awk .*) README\.md\)", ci).group(1)
    out = subprocess.run(["bash", "-c", f"{extract} README.md"], cwd=README.parent,
                         capture_output=True, text=True, check=True).stdout
    assert out.strip() == bash[1].strip()


def test_own_plant_example_runs_and_tracks(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(_blocks("python", GUIDES / "own-plant.md")[0], "own-plant.md example", "exec"), namespace)
    channel = namespace["result"].metrics()["channels"]["y"]
    assert namespace["result"].status == "ok"
    assert channel["rmse"] < 0.05            # 0.5 m reference amplitude
    assert (tmp_path / "out" / "my-plant" / "fig2_outputs.png").exists()


def test_embedded_c_example_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(_blocks("python", GUIDES / "embedded-c.md")[0], "embedded-c.md example", "exec"), namespace)
    u = namespace["u"]
    assert u[0] == pytest.approx(0.486 * 9.81, rel=1e-12) and list(u[1:]) == [0.0, 0.0, 0.0]
    assert namespace["ctrl"].weights.shape == (160,)
