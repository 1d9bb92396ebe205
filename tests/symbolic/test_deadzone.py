"""Dead-zone (1) and decomposition (2): CasADi expressions against the definition."""
import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from nnbs.symbolic import DeadZone, deadzone, deadzone_decomposition

positive = st.floats(min_value=1e-3, max_value=1e3, allow_nan=False, allow_infinity=False)
inputs = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False)

_u = ca.SX.sym("u")


def _functions(dz: DeadZone):
    s, d = deadzone_decomposition(_u, dz)
    return ca.Function("dz", [_u], [deadzone(_u, dz), s, d])


@settings(max_examples=300, deadline=None)
@given(positive, positive, positive, positive, inputs)
def test_decomposition_identity_and_bound(s_r, s_l, h_r, h_l, u):
    dz = DeadZone(s_r, s_l, h_r, h_l)
    uz, s, d = (float(v) for v in _functions(dz)(u))
    assert uz == pytest.approx(s * u + d, rel=1e-12, abs=1e-12 * max(1.0, abs(s * u)))
    assert abs(d) <= dz.d_bound * (1 + 1e-12)
    # the definition (1), written out independently
    expected = s_r * (u - h_r) if u >= h_r else (s_l * (u + h_l) if u <= -h_l else 0.0)
    assert uz == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_breakpoints_and_slopes():
    dz = DeadZone(s_r=2.0, s_l=3.0, h_r=0.5, h_l=0.25)
    f = _functions(dz)
    table = {  # u: (Uz, s, d) by hand
        0.5: (0.0, 2.0, -1.0),           # right breakpoint: first branch, output 0
        1.5: (2.0, 2.0, -1.0),
        0.2: (0.0, 2.0, -0.4),           # inside, u > 0: s = s_r, d = -s u
        0.0: (0.0, 3.0, 0.0),            # u = 0 takes s_l
        -0.25: (0.0, 3.0, 0.75),         # left breakpoint
        -1.25: (-3.0, 3.0, 0.75),
    }
    for u, (uz, s, d) in table.items():
        got = [float(v) for v in f(u)]
        assert got == pytest.approx([uz, s, d], abs=1e-15), u
    assert dz.d_bound == pytest.approx(1.0)


@pytest.mark.parametrize("field", ["s_r", "s_l", "h_r", "h_l"])
@pytest.mark.parametrize("value", [0.0, -2.0, float("nan"), float("inf")])
def test_non_positive_parameters_are_rejected(field, value):
    kwargs = dict(s_r=1.0, s_l=1.0, h_r=0.1, h_l=0.1)
    kwargs[field] = value
    with pytest.raises(ValueError, match=field):
        DeadZone(**kwargs)


_INF, _NAN = float("inf"), float("nan")
#: u: (Uz, s, d) by hand for DeadZone(2, 3, 0.5, 0.25): every branch at +-inf and NaN.
_NON_FINITE = {_INF: (_INF, 2.0, -1.0), -_INF: (-_INF, 3.0, 0.75), _NAN: (_NAN, _NAN, _NAN)}


@pytest.mark.parametrize("sym", [ca.SX, ca.MX])
@pytest.mark.parametrize("u", list(_NON_FINITE), ids=["inf", "-inf", "nan"])
def test_non_finite_inputs_propagate(sym, u):
    dz = DeadZone(s_r=2.0, s_l=3.0, h_r=0.5, h_l=0.25)
    x = sym.sym("u")
    s, d = deadzone_decomposition(x, dz)
    got = [float(v) for v in ca.Function("dz", [x], [deadzone(x, dz), s, d])(u)]
    np.testing.assert_array_equal(got, _NON_FINITE[u])


def test_nan_in_a_vector_stays_in_its_entry():
    dz = DeadZone(s_r=2.0, s_l=3.0, h_r=0.5, h_l=0.25)
    x = ca.SX.sym("u", 4)
    got = np.array(ca.Function("dz", [x], [deadzone(x, dz)])([_NAN, 0.1, 1.5, -1.25])).ravel()
    np.testing.assert_array_equal(got, [_NAN, 0.0, 2.0, -3.0])
