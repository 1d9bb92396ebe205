"""The public constructors of nnbs.symbolic check their inputs and name the field: symbols of the
wrong type (MX), a symbol that is not the plant's x, t or p, a math-module function applied to a
CasADi symbol (a NaN constant), and terms that are NaN at a point."""
import math

import casadi as ca
import pytest

from nnbs.symbolic import (Chain, ChainController, Controller, DeadZone, RBFBasis, StrictFeedbackPlant,
                           diagonal_centres)

DZ = DeadZone(1.0, 1.0, 0.1, 0.1)


def _chain(x, **terms):
    base = {"f": (0, -x[1]), "g": (1, 2 + ca.cos(x[0])), "delta": (0, 0)}
    base.update(terms)
    return Chain(states=(0, 1), deadzone=DZ, name="y", **base)


def test_a_valid_plant_is_accepted():
    x, t, k = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("k")
    plant = StrictFeedbackPlant(x, t, [_chain(x, g=(1, k * (2 + ca.cos(x[0]))), delta=(0, ca.sin(t)))], p=k)
    assert plant.nx == 2 and plant.parameter_names == ("k",)


def test_bind_puts_the_values_in_and_keeps_its_last_results():
    from nnbs.symbolic.plant import BOUND_KEPT
    x, t, k = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("k")
    plant = StrictFeedbackPlant(x, t, [_chain(x, g=(1, k * (2 + ca.cos(x[0]))))], p=k)
    two = plant.bind([2.0])
    assert float(ca.evalf(ca.substitute(ca.SX(two.chains[0].g[1]), x, ca.DM([0.0, 0.0])))) == 6.0
    assert plant.bind([2.0]) is two and plant.bind([3.0]) is not two
    for v in range(BOUND_KEPT):
        plant.bind([10.0 + v])
    assert plant.bind([2.0]) is not two                 # dropped: the oldest of more than BOUND_KEPT


@pytest.mark.parametrize("make, words", [
    (lambda x, t: StrictFeedbackPlant(ca.MX.sym("x", 2), t, []), "StrictFeedbackPlant.x: must be a column of scalar CasADi SX symbols (ca.SX.sym), got MX"),
    (lambda x, t: StrictFeedbackPlant(x, ca.MX.sym("t"), []), "StrictFeedbackPlant.t: must be a column of scalar CasADi SX symbols"),
    (lambda x, t: StrictFeedbackPlant(x, t, [_chain(x)], p=ca.MX.sym("k")), "StrictFeedbackPlant.p: must be a column of scalar CasADi SX symbols"),
    (lambda x, t: StrictFeedbackPlant(x, t, [_chain(x)], p=2 * ca.SX.sym("k")), "StrictFeedbackPlant.p: must be a column of scalar symbols (ca.SX.sym), not expressions"),
    (lambda x, t: StrictFeedbackPlant(x, ca.SX.sym("t", 2), [_chain(x)]), "StrictFeedbackPlant.t: must be one scalar symbol"),
    (lambda x, t: StrictFeedbackPlant(x, t, ["y"]), "StrictFeedbackPlant.chains[0]: must be an nnbs.symbolic.Chain"),
    (lambda x, t: _chain(x, g=(1, ca.MX.sym("k"))), "Chain[y].g of step 2: must be a number or a scalar CasADi SX expression, got an MX expression"),
    (lambda x, t: _chain(x, f=(0,)), "Chain[y].f: needs 2 expressions (one per state), got 1"),
    (lambda x, t: _chain(x, delta=(0, x)), "Chain[y].delta of step 2: must be a scalar, got shape (2, 1)"),
    (lambda x, t: _chain(x, g=(1, 2 + math.cos(x[0]))), "Chain[y].g of step 2 = nan holds a non-finite constant"),
    (lambda x, t: _chain(x, f=(0, -x[1] + math.sin(t))), "use casadi.sin, casadi.exp, ... instead"),
    (lambda x, t: StrictFeedbackPlant(x, t, [_chain(x, g=(1, ca.SX.sym("k") * 2))]),
     "StrictFeedbackPlant: Chain[y].g of step 2 uses k, not among the plant's x, t or p: add it to p"),
    (lambda x, t: StrictFeedbackPlant(x, t, [Chain((0, 1), (0, 0), (1, 1), (0, 0), DeadZone(ca.SX.sym("s"), 1, 1, 1), "y")]),
     "Chain[y].deadzone.s_r uses s, not among"),
    (lambda x, t: DeadZone(ca.MX.sym("s"), 1, 1, 1), "DeadZone.s_r = MX(s): must be a finite number > 0"),
])
def test_bad_inputs_name_the_field(make, words):
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    with pytest.raises(ValueError) as caught:
        make(x, t)
    assert words in str(caught.value) and "\n" not in str(caught.value)


def test_nonfinite_terms_at_a_point():
    x, t, k = ca.SX.sym("x", 2), ca.SX.sym("t"), ca.SX.sym("k")
    plant = StrictFeedbackPlant(x, t, [_chain(x, g=(1, k / x[0]), delta=(0, ca.log(t)))], p=k)
    assert plant.nonfinite_terms([0.0, 0.0], 0.0, [1.0]) == ["Chain[y].g of step 2", "Chain[y].delta of step 2"]
    assert plant.nonfinite_terms([1.0, 0.0], 1.0, [1.0]) == []


def test_controller_inputs_name_the_field():
    basis = RBFBasis(diagonal_centres(3, -1.0, 1.0, dim=2), widths=1.0, bias=True)
    with pytest.raises(ValueError, match=r"ChainController\[y\]\.K = 'fast': must be a number or 2 numbers"):
        ChainController(states=(0, 1), K="fast", g_min=0.5, beta=0.1, xi=0.1, eta=0.01, basis=basis, name="y")
    with pytest.raises(ValueError, match=r"ChainController\[y\]\.basis\[1\]: must be an nnbs.symbolic.RBFBasis"):
        ChainController(states=(0, 1), K=1.0, g_min=0.5, beta=0.1, xi=0.1, eta=0.01, basis=(basis, "x"), name="y")
    with pytest.raises(ValueError, match=r"Controller.chains\[0\]: must be an nnbs.symbolic.ChainController"):
        Controller([object()], nx=2)
