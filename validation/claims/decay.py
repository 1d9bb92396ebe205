"""How an error decays: exponential or finite time, judged from a measured trajectory.

The test uses the shape of ``ln E(t)``, where ``E(t) = max_{s >= t} |e(s)|`` is the monotone upper
envelope of the error (oscillations and zero crossings removed). The local decay rate
``lambda(E) = -d ln E / dt`` is measured between geometric levels ``E_m = E_0 q^m`` (the time
the envelope needs to fall by a factor ``q``) and regressed as ``ln lambda = c + p ln E``:

* exponential decay ``e' = -a e``: ``lambda = a`` at every level, ``p = 0``, and the time to
  enter a band grows like ``ln`` of the initial error;
* finite time ``e' = -k sig(e)^gamma``: ``lambda = k E^(gamma - 1)``, ``p = gamma - 1 < 0``
  (the rate grows without bound as ``E -> 0``: ``E`` reaches 0 at
  ``t = E_0^(1 - gamma) / (k (1 - gamma))``).

Only the part of the envelope between ``start_fraction * E_0`` and ``floor_factor * floor`` is
used, where ``floor`` is the ultimate error level (what disturbances and sampling leave), so
the residual band does not masquerade as a slowing decay.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["DECAY_KINDS", "EXPONENT_TOLERANCE", "DecayFit", "envelope", "fit_decay", "time_to_band"]

#: Verdicts of :func:`fit_decay`.
DECAY_KINDS = ("exponential", "finite_time", "slower_than_exponential", "undetermined")
#: ``|p| <= EXPONENT_TOLERANCE`` counts as exponential; ``p < -EXPONENT_TOLERANCE`` as finite time.
EXPONENT_TOLERANCE = 0.15
#: Fewest level crossings a fit needs.
MIN_LEVELS = 4


@dataclass(frozen=True)
class DecayFit:
    """Result of :func:`fit_decay`.

    Parameters
    ----------
    kind : str
        One of :data:`DECAY_KINDS`.
    p : float or None
        Rate exponent (``lambda ~ E^p``).
    gamma : float or None
        ``1 + p``, the finite-time exponent it implies.
    rate : float or None
        Decay rate at the largest level used, 1/s.
    levels : tuple of float
        The levels the fit used (error units).
    times : tuple of float
        Their crossing times, s.
    """

    kind: str
    p: float | None
    gamma: float | None
    rate: float | None
    levels: tuple[float, ...]
    times: tuple[float, ...]

    def rates(self) -> tuple[np.ndarray, np.ndarray]:
        """``(mid levels, decay rates)``: the geometric mean of consecutive levels and the rate
        ``ln(E_m / E_{m+1}) / (t_{m+1} - t_m)`` (1/s) between them."""
        levels, times = np.array(self.levels), np.array(self.times)
        return np.sqrt(levels[:-1] * levels[1:]), np.log(levels[:-1] / levels[1:]) / np.diff(times)

    def to_dict(self) -> dict:
        """The fit as plain data."""
        return asdict(self)


def envelope(e: np.ndarray) -> np.ndarray:
    """The non-increasing upper envelope ``E_k = max_{j >= k} |e_j|``.

    Parameters
    ----------
    e : numpy.ndarray
        The error (K,).

    Returns
    -------
    numpy.ndarray
        (K,), error units.
    """
    return np.maximum.accumulate(np.abs(np.asarray(e, dtype=float))[::-1])[::-1]


def time_to_band(t: np.ndarray, e: np.ndarray, band: float) -> float | None:
    """First time after which ``|e| <= band`` for good.

    Parameters
    ----------
    t : numpy.ndarray
        Times (K,), s.
    e : numpy.ndarray
        The error (K,).
    band : float
        The band, error units.

    Returns
    -------
    float or None
        The time, s; None if the error never stays inside.
    """
    E = envelope(e)
    inside = np.flatnonzero(E <= band)
    return None if inside.size == 0 else float(t[inside[0]])


def _crossing(t: np.ndarray, E: np.ndarray, k: int, level: float) -> float:
    """Time at which the envelope falls to ``level`` between samples ``k - 1`` and ``k``
    (``E[k] <= level < E[k - 1]``), interpolated linearly in ``ln E`` (exact for an exponential)."""
    if k == 0 or E[k] <= 0.0:
        return float(t[k])
    a, b = np.log(E[k - 1]), np.log(E[k])
    return float(t[k - 1] + (t[k] - t[k - 1]) * (a - np.log(level)) / (a - b))


def fit_decay(t: np.ndarray, e: np.ndarray, floor: float = 0.0, *, ratio: float = 0.5,
              start_fraction: float = 0.9, floor_factor: float = 3.0) -> DecayFit:
    """Classify the decay of an error (see the module docstring).

    Parameters
    ----------
    t : numpy.ndarray
        Times (K,), s.
    e : numpy.ndarray
        The error (K,).
    floor : float
        Ultimate error level (error units; 0 for an exact decay).
    ratio : float
        Spacing of the levels, 0 < ratio < 1.
    start_fraction, floor_factor : float
        The levels used lie between ``start_fraction * E_0`` and ``floor_factor * floor``.

    Returns
    -------
    DecayFit
        The kind, the rate exponent and the levels used.
    """
    t = np.asarray(t, dtype=float)
    E = envelope(e)
    if E.size < 2 or not np.all(np.isfinite(E)):
        return DecayFit("undetermined", None, None, None, (), ())
    high = start_fraction * E[0]
    low = max(floor_factor * floor, E[0] * 1e-9, np.finfo(float).tiny)
    levels, times = [], []
    level = high
    while level > low:
        k = np.flatnonzero(E <= level)
        if k.size == 0:
            break
        levels.append(level)
        times.append(_crossing(t, E, int(k[0]), level))
        level *= ratio
    undetermined = DecayFit("undetermined", None, None, None, tuple(levels), tuple(times))
    if len(levels) < MIN_LEVELS or np.any(np.diff(times) <= 0):
        return undetermined
    mids, rates = undetermined.rates()
    p, _ = np.polyfit(np.log(mids), np.log(rates), 1)
    p = float(p)
    if abs(p) <= EXPONENT_TOLERANCE:
        kind = "exponential"
    elif p < -EXPONENT_TOLERANCE:
        kind = "finite_time"
    else:
        kind = "slower_than_exponential"
    return DecayFit(kind, p, 1.0 + p, float(rates[0]), tuple(levels), tuple(times))
