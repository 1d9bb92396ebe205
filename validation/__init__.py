"""Everything around the symbolic model: scenarios, the one :class:`Problem`, simulation
(sampled, continuous, compiled fast path), the independent numpy oracle, analysis, checks of the
generated C, benchmarks and the ``nnbs`` CLI.

The names below are the public face, imported on first use (PEP 562), so that importing
``validation`` (the CLI's ``--help``, the pure-data schema, the numpy oracle) loads no CasADi.
"""
from __future__ import annotations

import importlib
from typing import Any

#: Public name -> module that defines it.
_EXPORTS = {
    "Problem": "validation.problem", "ProblemError": "validation.problem",
    "ContinuousOptions": "validation.options",
    "load_scenario": "validation.scenarios", "load_problem": "validation.scenarios",
    "ScenarioError": "validation.scenarios", "PlantModel": "validation.scenarios",
    "ParameterSpec": "validation.scenarios", "ChannelSpec": "validation.scenarios",
    "load_plugin": "validation.scenarios",
    "SimulationResult": "validation.sim", "simulate": "validation.sim",
    "simulate_sampled": "validation.sim", "simulate_continuous": "validation.sim",
    "simulate_fast": "validation.sim.fast", "simulate_batch": "validation.sim.fast",
    "compile_horizon": "validation.sim.fast", "CompileOptions": "validation.sim.fast",
    "analyze": "validation.analysis.report", "verify": "validation.checks.verify",
    "check_faults": "validation.checks.faults", "run_c_in_loop": "validation.checks.loop",
    "run_campaign": "validation.campaign", "CampaignResult": "validation.campaign",
    "LoopModel": "validation.sim.loop",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'validation' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


def __dir__() -> list[str]:
    return __all__
