"""nnbs.checks.loop: the C-controller-in-the-loop runner builds the problem's parameter vector
once per run, not once per sample (a scenario's problem has dozens of runtime parameters, and
reading them cost hundreds of microseconds per sample)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from nnbs.checks.loop import run_c_in_loop
from nnbs.problem import Problem
from nnbs.sim.sampled import simulate_sampled


def test_parameter_vector_is_built_once_per_run(problem, compiled, monkeypatch):
    built = []
    vector = Problem.p.fget
    monkeypatch.setattr(Problem, "p", property(lambda self: built.append(self) or vector(self)))
    for T in (0.02, 0.2):                        # 21 and 201 samples: the same count
        short = replace(problem, T=T)            # (checking a new Problem reads it too)
        built.clear()
        run = run_c_in_loop(short, compiled["double"])
        assert len(run.t) == short.samples + 1 and built == [short]
    np.testing.assert_array_equal(run.x, simulate_sampled(short).x)     # the same loop
