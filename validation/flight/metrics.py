"""Figures of merit of a flight (flight.json): per channel RMSE and max ``|error|`` over
``[window_start, T]`` (None unless the flight finished), peak ``|u|`` and ``|D(u)|``; the share of
samples with a rotor command at a speed limit; the horizontal drift (x, y are not controlled by the
paper's controller); the wind met (mean and standard deviation per world axis); and the same error
figures for the own-model run."""
from __future__ import annotations

import numpy as np

from nnbs.sim.metrics import finite_peak
from nnbs.sim.results import SimulationResult

from .loop import FlightRun

__all__ = ["CHANNELS", "UNITS", "channel_metrics", "flight_metrics", "own_model_metrics"]

CHANNELS = ("z", "phi", "theta", "psi")
UNITS = ("m", "rad", "rad", "rad")


def channel_metrics(t: np.ndarray, error: np.ndarray, u: np.ndarray, du: np.ndarray, finished: bool,
                    window_start: float = 2.0) -> dict:
    """The error and command figures per channel.

    Parameters
    ----------
    t : numpy.ndarray
        (K,) times, s.
    error : numpy.ndarray
        (K, 4) ``y - r``: z (m), phi, theta, psi (rad).
    u, du : numpy.ndarray
        (K, 4) commands and their dead-zone output, N and N m.
    finished : bool
        The run flew its horizon (else the error figures are None).
    window_start : float
        Start of the error window, s.

    Returns
    -------
    dict
        ``{channel: {rmse, max_error, peak_u, peak_Du}}``.
    """
    window = t >= window_start
    out = {}
    for j, name in enumerate(CHANNELS):
        e = error[window, j]
        ok = finished and e.size > 0
        out[name] = {"rmse": float(np.sqrt(np.mean(e ** 2))) if ok else None,
                     "max_error": float(np.max(np.abs(e))) if ok else None,
                     "peak_u": finite_peak(u[:, j]), "peak_Du": finite_peak(du[:, j])}
    return out


def flight_metrics(run: FlightRun, window_start: float = 2.0) -> dict:
    """The figures of merit of a flight (the module docstring).

    Parameters
    ----------
    run : FlightRun
    window_start : float
        Start of the error window, s.

    Returns
    -------
    dict
        Label, status, failure and its time, horizon flown, :func:`channel_metrics`, rotor-limit
        share, drift, wind met, wall and CPU time.
    """
    applied = np.isfinite(run.rotor_commands[:, 0])
    xy = run.position[:, :2]
    return {"label": run.label, "status": run.status, "failure": run.failure or None,
            "failure_time": run.failure_time, "T_flown": float(run.t[-1]),
            "channels": channel_metrics(run.t, run.error, run.u, run.Du, run.status == "ok", window_start),
            "rotor_limit_share": float(np.mean(run.at_limit[applied])) if applied.any() else None,
            "drift": {"max_abs_x": float(np.max(np.abs(xy[:, 0]))), "max_abs_y": float(np.max(np.abs(xy[:, 1]))),
                      "final_x": float(xy[-1, 0]), "final_y": float(xy[-1, 1])},
            "wind": {"mean": np.mean(run.wind, axis=0).tolist(), "std": np.std(run.wind, axis=0).tolist()},
            "wall_time": run.wall_time, "cpu_time": run.cpu_time}


def own_model_metrics(own: SimulationResult, window_start: float = 2.0) -> dict:
    """The same error figures for the own-model run.

    Parameters
    ----------
    own : SimulationResult
        The ``simulate_sampled`` run.
    window_start : float
        Start of the error window, s.

    Returns
    -------
    dict
        Status, failure time, :func:`channel_metrics`, wall time.
    """
    return {"status": own.status, "failure_time": own.status_time,
            "channels": channel_metrics(own.t, own.error, own.u, own.Uz, own.status == "ok", window_start),
            "wall_time": own.wall_time}
