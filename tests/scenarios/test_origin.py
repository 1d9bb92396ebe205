"""A Problem made from a scenario remembers it (``Problem.origin``): the scenario comes back with
the problem's runtime values folded in, a derived problem is exactly the edited file's, a plugin
plant's file travels with it, and a problem built in Python says in one line what it lacks; the
name rules are one rule for scenarios, problems and controllers."""
from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nnbs.names import C_NAME_RULE, NAME_RULE, c_name_problem, name_problem
from nnbs.problem import ProblemError, ScenarioOrigin
from nnbs.scenarios import ScenarioError, load_problem, load_scenario, parse_scenario
from nnbs.scenarios.origin import derive, scenario_of

PLANTS = Path(__file__).resolve().parents[1] / "plants"


def test_a_problem_from_a_scenario_remembers_it():
    sc = load_scenario("paper")
    problem = sc.problem()
    assert isinstance(problem.origin, ScenarioOrigin) and problem.origin.plugins == ()
    assert parse_scenario(problem.origin.scenario) == sc                # plain data, round trip
    assert problem.origin.scenario is not problem.origin.scenario       # a fresh copy each time
    assert scenario_of(problem) == sc
    assert load_problem("paper").origin == problem.origin


def test_the_scenario_of_a_changed_problem_has_its_runtime_values():
    problem = load_problem("paper")
    changed = replace(problem.with_parameters({"plant.m": 0.5, "channel.psi.deadzone.s_l": 2.0}),
                      x0=[0.1] + [0.0] * 7, T=3.0, Ts=5e-4, divergence_bound=50.0, name="heavy")
    sc = scenario_of(changed)
    assert (sc.plant.m, sc.channels[3].deadzone.s_l, sc.simulation.x0[0]) == (0.5, 2.0, 0.1)
    sim = sc.simulation
    assert (sim.T, sim.Ts, sim.divergence_bound, sc.name) == (3.0, 5e-4, 50.0, "heavy")
    rebuilt = sc.problem()
    assert rebuilt.parameters == changed.parameters and np.array_equal(rebuilt.x0, changed.x0)
    assert np.array_equal(rebuilt.w0, changed.w0) and (rebuilt.T, rebuilt.Ts) == (3.0, 5e-4)


def test_what_a_scenario_cannot_say_is_refused_in_one_line():
    problem = load_problem("paper")
    with pytest.raises(ProblemError, match="w0 is not the initial weights of its scenario") as info:
        scenario_of(replace(problem, w0=problem.w0 + 0.1), "a Dask campaign")
    assert "a Dask campaign cannot rebuild it" in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(ProblemError, match=r"Problem 'paper' was built in Python, not from a scenario: "
                                           r"the claims study needs a problem made from one"):
        scenario_of(replace(problem, origin=None), "the claims study")
    with pytest.raises(ProblemError, match=r"Problem\.origin = 'paper.toml': must be an nnbs\.problem\."
                                           r"ScenarioOrigin"):
        replace(problem, origin="paper.toml")


def test_a_derived_problem_is_the_edited_files():
    problem = load_problem("paper")

    def slower(d: dict) -> None:
        d["channel"][0]["xi"] = [0.02, 0.02]
    derived = derive(problem, slower, "paper -> slower")
    assert derived.controller.chains[0].xi == (0.02, 0.02) and derived.controller.chains[1].xi == (0.2, 0.2)
    assert scenario_of(derived).channels[0].xi == (0.02, 0.02)
    with pytest.raises(ScenarioError, match=r"paper -> broken: channel\[0\] \(z\)\.xi\[0\] = -1"):
        derive(problem, lambda d: d["channel"][0].update(xi=[-1, 0.2]), "paper -> broken")


def test_a_plugin_plant_travels_with_its_file_to_another_process():
    plugin = PLANTS / "third_order.py"
    problem = load_problem(PLANTS / "third_order.toml", [plugin])
    assert problem.origin.plugins == (str(plugin.resolve()),)
    # another process (as a Dask worker) rebuilds it from the origin alone
    code = ("import sys, json; from nnbs.problem import ScenarioOrigin; from nnbs.scenarios import "
            "known_plants, parse_scenario, plugin_models; origin = ScenarioOrigin(*json.loads(sys.argv[1])); "
            "plants = known_plants(plugin_models(origin.plugins)); "
            "p = parse_scenario(origin.scenario, 'origin', plants).problem(origin.plugins); "
            "print(p.name, p.controller.layout.nw, sorted(p.parameters))")
    import json
    out = subprocess.run([sys.executable, "-c", code, json.dumps([problem.origin.scenario_json,
                                                                  list(problem.origin.plugins)])],
                         capture_output=True, text=True, check=True).stdout.split(maxsplit=2)
    assert out[:2] == ["third-order", str(problem.controller.layout.nw)]
    assert out[2].strip() == str(sorted(problem.parameters))


def test_one_rule_for_names():
    assert name_problem("p" * 64) is None and name_problem("p" * 65) == NAME_RULE
    assert name_problem("my scenario") == NAME_RULE and name_problem(3) == NAME_RULE
    assert c_name_problem("c" * 64) is None and c_name_problem("c" * 65) == C_NAME_RULE
    assert c_name_problem("9lives") == C_NAME_RULE and c_name_problem("Quad") == C_NAME_RULE
    problem = load_problem("paper")
    long_name = replace(problem, name="x" * 64, controller_name=None)   # derived from the name
    assert long_name.controller_name == "x" * 64
    with pytest.raises(ProblemError, match=r"Problem\.name = 'xxx.*" + NAME_RULE[:20]):
        replace(problem, name="x" * 65)
    with pytest.raises(ProblemError, match=r"Problem\.controller_name = 'cc.*at most 64 characters"):
        replace(problem, controller_name="c" * 65)
    with pytest.raises(ScenarioError, match=r"name = 'xxx.*at most 64 characters"):
        load_scenario("paper").replace({"name": "x" * 65})
