"""The state the controller measures on a RotorPy vehicle (nnbs.flight.state): ZYX Euler angles
against scipy's ``Rotation``, Euler-angle rates against finite differences of the angles along a
rotation driven by constant body rates, and the start state round trip."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nnbs.flight.state import controller_state, euler_rates, euler_zyx


def test_euler_angles_match_scipy():
    for q in Rotation.random(200, random_state=3).as_quat():
        psi, theta, phi = Rotation.from_quat(q).as_euler("ZYX")
        np.testing.assert_allclose(euler_zyx(q), [phi, theta, psi], atol=1e-12)
        np.testing.assert_allclose(euler_zyx(-q), [phi, theta, psi], atol=1e-12)   # same rotation


@pytest.mark.parametrize("seed", range(5))
def test_euler_rates_are_the_derivative_of_the_angles(seed):
    """R(t) = R0 exp(t [w]x) turns at the constant body rate w: d/dt of its ZYX angles (central
    differences) equals the kinematic transform of w, not w itself."""
    rng = np.random.default_rng(seed)
    R0 = Rotation.from_euler("ZYX", rng.uniform([-3, -1.2, -1.2], [3, 1.2, 1.2]))
    w = rng.uniform(-2, 2, 3)
    h = 1e-6

    def angles(t):
        return euler_zyx((R0 * Rotation.from_rotvec(w * t)).as_quat())
    numeric = (angles(h) - angles(-h)) / (2 * h)
    np.testing.assert_allclose(euler_rates(angles(0.0), w), numeric, rtol=1e-6, atol=1e-7)
    assert np.max(np.abs(euler_rates(angles(0.0), w) - w)) > 1e-3     # the transform matters here


def test_controller_state_layout():
    q = Rotation.from_euler("ZYX", [0.3, -0.2, 0.1]).as_quat()
    x = controller_state(np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, -0.4]), q, np.zeros(3))
    np.testing.assert_allclose(x, [3.0, -0.4, 0.1, 0.0, -0.2, 0.0, 0.3, 0.0], atol=1e-12)


def test_start_state_round_trip():
    pytest.importorskip("rotorpy")
    from nnbs.flight.loop import initial_rotorpy_state
    from nnbs.flight.vehicles import load_vehicle
    x0 = np.array([0.5, -0.2, 0.1, 0.3, -0.15, -0.2, 0.4, 0.25])
    s = initial_rotorpy_state(load_vehicle("hummingbird"), x0)
    np.testing.assert_allclose(controller_state(s[0:3], s[3:6], s[6:10], s[10:13]), x0, atol=1e-12)
