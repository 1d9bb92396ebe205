"""Fixtures of the checks' tests: the two-chain plugin plant of ``tests/plants/two_chain.py``
(chains of order 3 and 2, T = 10 s, period 1.5 s) as its scenario file builds it."""
import sys
from pathlib import Path

import pytest

PLANTS = Path(__file__).resolve().parents[1] / "plants"
TWO_CHAIN_SCENARIO = PLANTS / "two_chain.toml"
TWO_CHAIN_PLUGIN = PLANTS / "two_chain.py"


@pytest.fixture(scope="session")
def two_chain():
    """The two-chain problem of ``two_chain.toml`` (its model from ``two_chain.py``)."""
    from nnbs.scenarios import load_plugin, load_problem
    return load_problem(TWO_CHAIN_SCENARIO, load_plugin(TWO_CHAIN_PLUGIN))
