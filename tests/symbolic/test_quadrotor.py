"""Quadrotor (31)-(34): f and g against hand-derived values; the plant's right-hand side."""
import math

import casadi as ca
import numpy as np
import pytest

from nnbs.symbolic import DeadZone, QuadrotorParameters, quadrotor_f_g, quadrotor_plant

P = QuadrotorParameters()


def _f_g(x):
    xs = ca.SX.sym("x", 8)
    f, g = quadrotor_f_g(xs, P)
    fun = ca.Function("fg", [xs], [ca.vertcat(*f), ca.vertcat(*g)])
    return [np.array(v).ravel() for v in fun(x)]


def test_hover_at_rest():
    f, g = _f_g(np.zeros(8))
    assert f == pytest.approx([-9.81, 0.0, 0.0, 0.0], abs=1e-15)
    assert g == pytest.approx([1 / 0.486, 1 / 3.8278e-3, 1 / 3.8278e-3, 1 / 7.6566e-3], rel=1e-15)


def test_general_state_by_hand():
    x = np.array([0.3, 2.0, 0.2, 1.5, -0.1, -0.5, 0.4, 3.0])
    f, g = _f_g(x)
    Ix, Iy, Iz = 3.8278e-3, 3.8278e-3, 7.6566e-3
    # a1 = -Kaz/m; a2 = -Kax3/Ix, a3 = (Iy - Iz)/Ix, a4 = 0 (Omega_r = 0); a5 = -Kax5/Iy,
    # a6 = (Iz - Ix)/Iy, a7 = 0; a8 = -Kax7/Iz, a9 = (Ix - Iy)/Iz = 0
    expected_f = [
        -6.354e-4 / 0.486 * 2.0 - 9.81,
        -5.567e-4 / Ix * 1.5 ** 2 + (Iy - Iz) / Ix * 3.0 * -0.5,
        -5.567e-4 / Iy * 0.25 + (Iz - Ix) / Iy * 3.0 * 1.5,
        -6.354e-4 / Iz * 9.0,
    ]
    assert f == pytest.approx(expected_f, rel=1e-13)
    assert g[0] == pytest.approx(math.cos(0.2) * math.cos(-0.1) / 0.486, rel=1e-14)


def test_gyroscopic_and_yaw_terms():
    p = QuadrotorParameters(Omega_r=100.0, Ix=0.004, Iy=0.005)
    xs = ca.SX.sym("x", 8)
    f, _ = quadrotor_f_g(xs, p)
    fun = ca.Function("f", [xs], [ca.vertcat(*f)])
    x = np.array([0, 0, 0, 0.5, 0, 2.0, 0, 0.0])
    got = np.array(fun(x)).ravel()
    a2, a4 = -5.567e-4 / 0.004, -2.8385e-5 * 100 / 0.004  # a3 multiplies x8 = 0
    a5, a7 = -5.567e-4 / 0.005, 2.8385e-5 * 100 / 0.005
    a9 = (0.004 - 0.005) / 7.6566e-3
    assert got == pytest.approx([-9.81, a2 * 0.25 + a4 * 2.0, a5 * 4.0 + a7 * 2.0, a9 * 0.5 * 2.0], rel=1e-13)


def test_plant_rhs_with_deadzone_and_disturbance():
    dz = [DeadZone(1.0, 2.0, 0.001, 0.4)] * 4
    plant = quadrotor_plant(P, dz, lambda j, t: 3 * ca.sin(2 * t))
    x = np.array([0, 0.1, 0, 0, 0, 0, 0, 0.0])
    u = np.array([5.0, 0.2, -1.0, 0.0])
    t = 0.3
    xdot = np.array(plant.dynamics(x, u, t, [])).ravel()
    d = 3 * math.sin(0.6)
    uz = [5.0 - 0.001, 0.2 - 0.001, 2.0 * (-1.0 + 0.4), 0.0]
    expected = [0.1, -6.354e-4 / 0.486 * 0.1 - 9.81 + uz[0] / 0.486 + d,
                0, uz[1] / 3.8278e-3 + d, 0, uz[2] / 3.8278e-3 + d, 0, d]
    assert xdot == pytest.approx(expected, rel=1e-13)
