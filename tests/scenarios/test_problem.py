"""nnbs.problem: the Problem checks every field when made (one-line errors naming the field),
fills the defaults, and derives copies with other parameter values."""
from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from nnbs.symbolic import Chain, ChainController, Controller, DeadZone, RBFBasis, StrictFeedbackPlant, diagonal_centres
from nnbs.options import ContinuousOptions
from nnbs.problem import Problem, ProblemError


def _parts(g_min=(0.2, 0.5)):
    x, t, k = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("k")
    plant = StrictFeedbackPlant(x, t, [Chain((0, 1), (0, -x[0] ** 3), (1, k * (2 + ca.cos(x[0]))),
                                             (0, 0.5 * ca.sin(t)), DeadZone(1.0, 0.8, 0.1, 0.2), "y")], p=k)
    basis = RBFBasis(diagonal_centres(5, -2.0, 2.0, dim=2), widths=1.0, bias=True)
    design = ChainController((0, 1), K=10.0, g_min=g_min, beta=0.2, xi=2.0, eta=0.01, basis=basis, name="y")
    return plant, Controller([design], nx=2, projection=True), t


def _problem(**changes) -> Problem:
    plant, controller, t = _parts()
    fields = dict(plant=plant, controller=controller, reference=0.5 * ca.sin(t), T=1.0, parameters={"k": 1.0})
    fields.update(changes)
    return Problem(**fields)


def test_defaults_and_derived_fields():
    p = _problem()
    assert p.Ts == 1e-3 and p.samples == 1000 and p.name == "problem" and p.controller_name == "problem"
    assert np.array_equal(p.x0, [0.0, 0.0]) and p.output_units == ("",) and p.state_names == ("y", "y_dot")
    w = p.controller.layout.unpack(p.w0)
    assert w[(0, 1, "W")][-1] == 0.2 and w[(0, 2, "W")][-1] == 0.5          # G^ starts on its floors
    assert sum(np.count_nonzero(v) for v in w.values()) == 2
    assert float(p.reference(np.pi / 2, p.p)) == pytest.approx(0.5)
    assert np.array_equal(p.p, [1.0]) and p.with_parameters({"k": 2.0}).parameters == {"k": 2.0}
    assert replace(p, T=2.0).reference is p.reference          # normalised once, shared by copies
    named = _problem(w0={("y", 2, "W"): 0.7, ("y", 1, "V"): [0.1] * 6})
    parts = named.controller.layout.unpack(named.w0)
    assert np.all(parts[(0, 2, "W")] == 0.7) and np.all(parts[(0, 1, "V")] == 0.1)
    assert np.all(parts[(0, 1, "W")] == 0.0)


def test_reference_forms_agree():
    plant, controller, t = _parts()
    as_function = _problem(reference=ca.Function("r", [t], [0.5 * ca.sin(t)]))
    with_p = _problem(reference=ca.Function("r", [t, plant.p], [0.5 * plant.p * ca.sin(t)]))
    p = _problem()
    for q in (as_function, with_p):
        assert float(q.reference(1.3, q.p)) == pytest.approx(float(p.reference(1.3, p.p)), rel=1e-15)
    assert float(_problem(reference=0.25).reference(7.0, [1.0])) == 0.25


BAD = [
    ("plant", {"plant": "quadrotor"}, "Problem.plant"),
    ("controller", {"controller": None}, "Problem.controller"),
    ("T nan", {"T": float("nan")}, r"Problem\.T = nan: must be a finite number > 0"),
    ("T negative", {"T": -1.0}, r"Problem\.T = -1\.0"),
    ("T string", {"T": "10"}, r"Problem\.T = '10'"),
    ("Ts zero", {"Ts": 0.0}, r"Problem\.Ts = 0\.0"),
    ("Ts > T", {"Ts": 2.0}, r"Problem\.Ts = 2\.0: must be <= T = 1 s"),
    ("Ts bool", {"Ts": True}, r"Problem\.Ts = True"),
    ("x0 length", {"x0": np.zeros(3)}, r"Problem\.x0 .*must be 2 finite numbers .*got 3"),
    ("x0 nan", {"x0": [0.0, np.nan]}, r"Problem\.x0"),
    ("w0 length", {"w0": np.zeros(13)}, r"Problem\.w0 .*must be 24 finite numbers"),
    ("w0 word", {"w0": "ones"}, r"Problem\.w0 = 'ones': must be 'floor', 'zero'"),
    ("w0 block", {"w0": {("z", 1, "W"): 1.0}}, r"Problem\.w0 .*no such block"),
    ("w0 block size", {"w0": {("y", 1, "W"): [1.0, 2.0]}}, r"Problem\.w0 .*need one number or 6"),
    ("reference lambda", {"reference": lambda t: 0.0}, r"Problem\.reference .*not a Python callable"),
    ("reference size", {"reference": [0.0, 1.0]}, r"Problem\.reference .*must give 1 values"),
    ("reference MX", {"reference": ca.MX.sym("t")}, r"Problem\.reference .*SX"),
    ("reference free symbol", {"reference": ca.SX.sym("s")}, r"Problem\.reference .*only the plant's t and p"),
    ("parameters missing", {"parameters": {}}, r"Problem\.parameters = \{\}: .*missing \['k'\]"),
    ("parameters unknown", {"parameters": {"k": 1.0, "m": 2.0}}, r"Problem\.parameters .*unknown \['m'\]"),
    ("parameter nan", {"parameters": {"k": float("inf")}}, r"Problem\.parameters\['k'\] = inf"),
    ("name", {"name": "my plant"}, r"Problem\.name = 'my plant'"),
    ("name too long", {"name": "x" * 300}, r"Problem\.name .*1-64"),
    ("controller_name", {"controller_name": "9lives"}, r"Problem\.controller_name = '9lives'"),
    ("output_units empty", {"output_units": ()}, r"Problem\.output_units = \(\): must be 1 strings"),
    ("input_units type", {"input_units": (3,)}, r"Problem\.input_units"),
    ("divergence_bound", {"divergence_bound": 0}, r"Problem\.divergence_bound = 0"),
    ("continuous", {"continuous": {"method": "bdf"}}, r"Problem\.continuous"),
    ("state_scale", {"state_scale": [1.0, -1.0]}, r"Problem\.state_scale"),
    ("state_names", {"state_names": ("a",)}, r"Problem\.state_names .*2 strings"),
    ("too many samples", {"T": 1e9}, r"Problem\.T = 1e\+09, Problem\.Ts = 0\.001: .*samples per run"),
    ("tiny Ts", {"Ts": 1e-300}, r"Problem\.T = 1, Problem\.Ts = 1e-300: .*more than the limit"),
    ("integrator work", {"T": 1e4, "continuous": ContinuousOptions(output_dt=1e-3, max_steps=10 ** 6)},
     r"Problem\.continuous .*integrator steps per run"),
]


@pytest.mark.parametrize("label, changes, match", BAD, ids=[b[0] for b in BAD])
def test_bad_fields_are_one_line_errors_naming_the_field(label, changes, match):
    with pytest.raises(ProblemError, match=match) as info:
        _problem(**changes)
    assert "\n" not in str(info.value)


def test_zero_floor_needs_a_positive_initial_g_hat():
    plant, controller, t = _parts(g_min=(0.0, 0.5))
    base = dict(plant=plant, controller=controller, reference=0.5 * ca.sin(t), T=1.0, parameters={"k": 1.0})
    with pytest.raises(ProblemError, match=r"Problem\.w0: G\^ of y step 1 is 0 at the start; G\^\(0\) = max"):
        Problem(**base, w0="zero")
    ok = Problem(**base, w0={("y", 1, "W"): [0, 0, 0, 0, 0, 0.3], ("y", 2, "W"): [0, 0, 0, 0, 0, 0.5]})
    assert ok.w0.max() == 0.5                                   # the paper's literal law is allowed


def test_with_parameters_rejects_unknown_names():
    with pytest.raises(ProblemError, match=r"unknown \['mass'\]; the plant's parameters are \['k'\]"):
        _problem().with_parameters({"mass": 1.0})


def test_symbolic_parts_check_their_fields():
    plant, controller, t = _parts()
    with pytest.raises(ValueError, match="K = -1.0: must be finite and > 0"):
        ChainController((0, 1), K=-1.0, g_min=0.1, beta=0.2, xi=0.2, eta=0.01,
                        basis=controller.chains[0].basis[0], name="y")
    with pytest.raises(ValueError, match="needs 2 values"):
        ChainController((0, 1), K=(1.0, 2.0, 3.0), g_min=0.1, beta=0.2, xi=0.2, eta=0.01,
                        basis=controller.chains[0].basis[0], name="y")
    with pytest.raises(ValueError, match="StrictFeedbackPlant.p: must be a column of scalar symbols"):
        StrictFeedbackPlant(plant.x, t, plant.chains, p=ca.SX.sym("k") * 2)
    with pytest.raises(ValueError, match="parameter names"):
        StrictFeedbackPlant(plant.x, t, plant.chains, p=ca.vertcat(ca.SX.sym("k"), ca.SX.sym("k")))
    assert ContinuousOptions().method == "bdf"
