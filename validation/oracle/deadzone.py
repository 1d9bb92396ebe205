"""The asymmetric dead-zone, eqs. (1) and (2) (README, Deviations: slopes and breakpoints are
magnitudes), in plain numpy: the oracle's own, written from the equations."""
from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["check_deadzone", "deadzone", "deadzone_decomposition", "deadzone_scalar"]


def check_deadzone(s_r: Any, s_l: Any, h_r: Any, h_l: Any) -> None:
    """Raise ``ValueError`` unless every slope and breakpoint is a finite magnitude > 0
    (README, Deviations).

    Parameters
    ----------
    s_r, s_l : array_like
        Slopes, output per input unit (> 0, broadcast against ``u``).
    h_r, h_l : array_like
        Breakpoints, input units (> 0).
    """
    for name, v in (("s_r", s_r), ("s_l", s_l), ("h_r", h_r), ("h_l", h_l)):
        a = np.asarray(v, dtype=float)
        if not (np.all(np.isfinite(a)) and np.all(a > 0)):
            raise ValueError(f"dead-zone {name} = {v}: slopes and breakpoints must be positive "
                             f"magnitudes (README, Deviations)")


def deadzone(u: Any, s_r: Any, s_l: Any, h_r: Any, h_l: Any) -> np.ndarray:
    """Dead-zone output ``Uz(u)``, eq. (1) (README, Deviations), elementwise; NaN stays NaN,
    ``+-inf`` gives ``+-inf``.

    Parameters
    ----------
    u : array_like
        Commands, input units.
    s_r, s_l : array_like
        Slopes, output per input unit (> 0, broadcast against ``u``).
    h_r, h_l : array_like
        Breakpoints, input units (> 0).

    Returns
    -------
    numpy.ndarray
        ``Uz(u)``, the shape of ``u`` broadcast with the parameters.
    """
    check_deadzone(s_r, s_l, h_r, h_l)
    u = np.asarray(u, dtype=float)
    s_r, s_l, h_r, h_l = (np.asarray(v, dtype=float) for v in (s_r, s_l, h_r, h_l))
    right = s_r * (u - h_r)
    left = s_l * (u + h_l)
    inside = np.where(np.isnan(u), np.nan, 0.0)
    return np.where(u >= h_r, right, np.where(u <= -h_l, left, inside))


def deadzone_decomposition(u: Any, s_r: Any, s_l: Any, h_r: Any,
                           h_l: Any) -> tuple[np.ndarray, np.ndarray]:
    """Decomposition ``Uz(u) = s(u) u + d(u)``, eq. (2): ``s = s_r`` for ``u > 0`` else
    ``s_l``; ``d = -s h_r`` (u >= h_r), ``-s u`` (inside), ``s h_l`` (u <= -h_l); both NaN at NaN.

    Parameters
    ----------
    u : array_like
        Commands, input units.
    s_r, s_l : array_like
        Slopes, output per input unit (> 0, broadcast against ``u``).
    h_r, h_l : array_like
        Breakpoints, input units (> 0).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``(s, d)``, each the shape of ``u``.
    """
    check_deadzone(s_r, s_l, h_r, h_l)
    u = np.asarray(u, dtype=float)
    s_r, s_l, h_r, h_l = (np.asarray(v, dtype=float) for v in (s_r, s_l, h_r, h_l))
    s = np.where(np.isnan(u), np.nan, np.where(u > 0, s_r, s_l))
    d = np.where(u >= h_r, -s * h_r, np.where(u <= -h_l, s * h_l, -s * u))
    return s, d


def deadzone_scalar(u: float, s_r: float, s_l: float, h_r: float, h_l: float) -> float:
    """Eq. (1) for one float (as :func:`deadzone`, without the array overhead).

    Parameters
    ----------
    u : float
        The command, input units.
    s_r, s_l, h_r, h_l : float
        Slopes and breakpoints (magnitudes > 0, not checked here).

    Returns
    -------
    float
    """
    if u >= h_r:
        return s_r * (u - h_r)
    if u <= -h_l:
        return s_l * (u + h_l)
    if u != u:  # NaN propagates
        return u
    return 0.0
