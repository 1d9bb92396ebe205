"""Property tests (hypothesis) of the "paper" controller over its operating region."""
import casadi as ca
import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from nnbs.scenarios.build import build_problem
from nnbs.scenarios.schema import load_scenario

PROBLEM = build_problem(load_scenario("paper"))
CTRL = PROBLEM.controller
NW = CTRL.layout.nw

finite = dict(allow_nan=False, allow_infinity=False)
states = arrays(float, 8, elements=st.floats(-3.0, 3.0, **finite))          # m, m/s, rad, rad/s
refs = arrays(float, 4, elements=st.floats(-2.0, 2.0, **finite))
weights = arrays(float, NW, elements=st.floats(-50.0, 50.0, **finite))

# raw estimates W^T Theta of every step, and their projected rates along Theta
_x, _r, _w = (ca.SX.sym(n, k) for n, k in (("x", 8), ("r", 4), ("w", NW)))
_w_dot = CTRL.adaptation(_x, _r, _w)
_raw, _along = [], []
for j, chain in enumerate(CTRL.chains):
    for i in range(chain.order):
        theta = chain.basis[i](ca.vertcat(*[_x[s] for s in chain.states]))
        block = CTRL.layout.block(j, i + 1, "W").slice
        _raw.append(ca.dot(_w[block], theta))
        _along.append(ca.dot(_w_dot[block], theta))
RAW_AND_RATE = ca.Function("raw_rate", [_x, _r, _w], [ca.vertcat(*_raw), ca.vertcat(*_along)])
G_MIN = np.array([g for chain in CTRL.chains for g in chain.g_min])


@settings(max_examples=200, deadline=None)
@given(states, refs, weights)
def test_outputs_are_finite_over_the_operating_region(x, r, w):
    u, z, alpha, F_hat, G_hat = (np.array(v) for v in CTRL.control(x, r, w))
    w_next = np.array(CTRL.step(PROBLEM.Ts)(x, r, w)[1])
    for value in (u, z, alpha, F_hat, G_hat, w_next):
        assert np.all(np.isfinite(value))
    assert np.all(G_hat.ravel() >= G_MIN)


@settings(max_examples=200, deadline=None)
@given(states, refs, weights)
def test_projection_never_pushes_an_estimate_below_its_floor(x, r, w):
    """With projection on, at or below the floor the law (22) does not lower W^T Theta."""
    raw, along = (np.array(v).ravel() for v in RAW_AND_RATE(x, r, w))
    at_floor = raw <= G_MIN
    assert np.all(along[at_floor] >= -1e-9 * (1 + np.abs(raw[at_floor])))
