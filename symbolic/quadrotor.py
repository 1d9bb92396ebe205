"""The quadrotor of eqs. (31)-(34) with the Mokhtari/Benallegue parameter table (README, Deviations).

State ``x = [z, z', phi, phi', theta, theta', psi, psi']`` (paper x1..x8); chains (x1,x2),
(x3,x4), (x5,x6), (x7,x8); inputs u1 thrust (N), u2..u4 torques (N m).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .plant import Chain, StrictFeedbackPlant

__all__ = ["CHANNELS", "QuadrotorParameters", "quadrotor_f_g", "quadrotor_plant"]

#: Channel names in state order.
CHANNELS = ("z", "phi", "theta", "psi")


@dataclass(frozen=True)
class QuadrotorParameters:
    """Physical parameters, SI units (defaults: README, Deviations, the Mokhtari/Benallegue
    table); each may be a runtime parameter (a CasADi SX symbol).

    Parameters
    ----------
    m : float
        Mass, kg.
    g : float
        Gravity, m/s^2.
    Ix, Iy, Iz : float
        Inertias, kg m^2.
    Jr : float
        Rotor inertia, kg m^2.
    Omega_r : float
        Rotor speed residual, rad/s.
    Kaz, Kax3, Kax5, Kax7 : float
        Drag coefficients (altitude, roll, pitch, yaw).
    """

    m: float = 0.486          # kg
    g: float = 9.81           # m/s^2
    Ix: float = 3.8278e-3     # kg m^2
    Iy: float = 3.8278e-3     # kg m^2
    Iz: float = 7.6566e-3     # kg m^2
    Jr: float = 2.8385e-5     # kg m^2, rotor inertia
    Omega_r: float = 0.0      # rad/s, rotor speed residual
    Kaz: float = 6.354e-4     # drag coefficients
    Kax3: float = 5.567e-4
    Kax5: float = 5.567e-4
    Kax7: float = 6.354e-4


def quadrotor_f_g(x, p: QuadrotorParameters) -> tuple[list, list]:
    """``f_j``, ``g_j`` of the second equation of chain j, eqs. (31)-(34).

    README, Deviations: dissipative drag signs ``a2 = -Kax3/Ix`` (a5, a8 alike) and the
    rigid-body ``a9 = (Ix - Iy)/Iz``.

    Parameters
    ----------
    x : SX (8,)
        ``[z, z', phi, phi', theta, theta', psi, psi']``.
    p : QuadrotorParameters

    Returns
    -------
    f, g : list of SX
        Four each (z, phi, theta, psi).
    """
    a1 = -p.Kaz / p.m
    a2, a3, a4 = -p.Kax3 / p.Ix, (p.Iy - p.Iz) / p.Ix, -p.Jr * p.Omega_r / p.Ix
    a5, a6, a7 = -p.Kax5 / p.Iy, (p.Iz - p.Ix) / p.Iy, p.Jr * p.Omega_r / p.Iy
    a8, a9 = -p.Kax7 / p.Iz, (p.Ix - p.Iy) / p.Iz
    f = [a1 * x[1] - p.g,
         a2 * x[3] ** 2 + a3 * x[7] * x[5] + a4 * x[5],
         a5 * x[5] ** 2 + a6 * x[7] * x[3] + a7 * x[5],
         a8 * x[7] ** 2 + a9 * x[3] * x[5]]
    g = [ca.cos(x[2]) * ca.cos(x[4]) / p.m, 1.0 / p.Ix, 1.0 / p.Iy, 1.0 / p.Iz]
    return f, g


def quadrotor_plant(p: QuadrotorParameters, deadzones, disturbances=None, parameters=None) -> StrictFeedbackPlant:
    """The quadrotor as a :class:`StrictFeedbackPlant`: four order-2 chains, first steps
    ``x_{2j}' = x_{2j+1}`` exactly, ``delta_j(t)`` on the second equation.

    ``deadzones``: four :class:`DeadZone`; ``disturbances``: ``None`` or a callable
    ``j, t -> expression`` giving ``delta_j(t)``; ``parameters``: the runtime parameter symbols
    (SX column) that ``p``, ``deadzones`` and ``disturbances`` use, if any.

    Parameters
    ----------
    p : QuadrotorParameters
    deadzones : sequence of DeadZone
        Four.
    disturbances : callable, optional
    parameters : SX, optional

    Returns
    -------
    StrictFeedbackPlant
    """
    x = ca.SX.sym("x", 8)
    t = ca.SX.sym("t")
    f, g = quadrotor_f_g(x, p)
    chains = []
    for j, name in enumerate(CHANNELS):
        delta = disturbances(j, t) if disturbances is not None else 0
        chains.append(Chain((2 * j, 2 * j + 1), (0, f[j]), (1, g[j]), (0, delta), deadzones[j], name))
    return StrictFeedbackPlant(x, t, chains, parameters)
