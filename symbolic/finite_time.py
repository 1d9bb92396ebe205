"""The finite-time term ``-k_i sig(z_i)^gamma`` of the finite-time option of (11) and (17).

``sig(z)^gamma = |z|^gamma sign(z)`` with ``0 < gamma < 1`` is the standard finite-time
feedback: ``z' = -k sig(z)^gamma`` reaches ``z = 0`` at ``t = |z(0)|^(1 - gamma) / (k (1 - gamma))``,
while ``z' = -K z`` only decays like ``e^(-K t)``. The paper's laws (11), (17) have no such term
(README, "Deviations from the paper": the proof gives exponential convergence to a bound); the
option adds it inside the bracket of every step, ``[-F^_i - K_i z_i - k_i sig(z_i)^gamma]``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

__all__ = ["FiniteTime", "sig_power"]


@dataclass(frozen=True)
class FiniteTime:
    """Finite-time option of one chain.

    Parameters
    ----------
    gamma : float
        Exponent, 0 < gamma < 1 (dimensionless).
    k : tuple of float
        Gains, one per step, >= 0 (in the units of ``K_i z_i`` per unit of ``|z_i|^gamma``).
    """

    gamma: float
    k: tuple[float, ...]

    def __post_init__(self) -> None:
        gamma = float(self.gamma)
        if not (math.isfinite(gamma) and 0.0 < gamma < 1.0):
            raise ValueError(f"FiniteTime.gamma = {self.gamma}: must be in (0, 1)")
        k = tuple(float(v) for v in self.k)
        if not k or not all(math.isfinite(v) and v >= 0.0 for v in k):
            raise ValueError(f"FiniteTime.k = {self.k}: must be one or more finite values >= 0")
        object.__setattr__(self, "gamma", gamma)
        object.__setattr__(self, "k", k)


def sig_power(z, gamma):
    """``sig(z)^gamma = sign(z) |z|^gamma`` (SX, or a number): ``pow`` of ``fabs(z)`` with a
    positive exponent, times ``sign(z)``, so it is exactly 0 at ``z = 0`` (no ``0^negative``,
    no NaN) and odd in ``z``; C: ``casadi_sign(z) * pow(fabs(z), gamma)``.

    Parameters
    ----------
    z : SX or float
    gamma : SX or float

    Returns
    -------
    SX or float
    """
    return ca.sign(z) * ca.power(ca.fabs(z), gamma)
