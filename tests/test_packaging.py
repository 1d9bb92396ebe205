"""The install is one import package, ``nnbs``: the three folders map onto ``nnbs``,
``nnbs.symbolic`` and ``nnbs.codegen`` (pyproject.toml), and nothing named after a folder is
importable (``symbolic``, ``codegen`` and ``validation`` are other projects' names on PyPI)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from nnbs.scenarios.rules import read_toml

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"validation": "nnbs", "symbolic": "nnbs.symbolic", "codegen": "nnbs.codegen"}


def _package_names() -> set[str]:
    """Every folder with an ``__init__.py`` below the three roots, as its import name."""
    names = set()
    for folder, name in FOLDERS.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder).parts
            names.add(".".join((name, *rel)))
    return names


def test_pyproject_lists_every_package_and_maps_the_folders():
    tool = read_toml(ROOT / "pyproject.toml")["tool"]["setuptools"]
    assert tool["package-dir"] == {name: folder for folder, name in FOLDERS.items()}
    assert set(tool["packages"]) == _package_names()


def test_only_nnbs_is_importable_outside_the_repository(tmp_path):
    code = ("import importlib, importlib.util, pkgutil, sys\n"
            "import nnbs, nnbs.symbolic, nnbs.codegen\n"
            "nnbs.Problem; nnbs.simulate_sampled\n"
            "for pkg in (nnbs, nnbs.symbolic, nnbs.codegen):\n"
            "    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
            "        if not m.name.endswith('__main__'):\n"
            "            importlib.import_module(m.name)\n"
            "found = [n for n in ('validation', 'symbolic', 'codegen') if importlib.util.find_spec(n)]\n"
            "loaded = [m for m in sys.modules if m.split('.')[0] in ('validation', 'symbolic', 'codegen')]\n"
            "assert not found and not loaded, (found, loaded)\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path)
