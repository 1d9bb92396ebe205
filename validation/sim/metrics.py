"""Tracking metrics of a :class:`~nnbs.sim.results.SimulationResult` (per channel)."""
from __future__ import annotations

import numpy as np

from nnbs.tables import MISSING, cell, markdown_table

__all__ = ["SETTLING_BAND", "compute_metrics", "finite_peak", "format_table", "settling_time"]

#: Settling band: ``|e| <= SETTLING_BAND * max_t |r_j(t)|`` (2 %).
SETTLING_BAND = 0.02


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> float | None:
    """The settling time of an error signal.

    Parameters
    ----------
    t : numpy.ndarray
        (K,) times, s.
    e : numpy.ndarray
        (K,) the error.
    band : float
        The band, in the error's unit.

    Returns
    -------
    float or None
        First time (s) after which ``|e|`` stays within ``band``; None if it never settles.
    """
    outside = np.flatnonzero(np.abs(e) > band)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return None
    return float(t[outside[-1] + 1])


def finite_peak(u: np.ndarray) -> float | None:
    """Largest finite ``|u|`` of an array of any shape, in its unit (None when there is none: an
    empty or all non-finite record)."""
    finite = np.abs(u[np.isfinite(u)])
    return float(finite.max()) if finite.size else None


def compute_metrics(result, window_start: float = 2.0) -> dict:
    """The metrics of a run.

    Parameters
    ----------
    result : SimulationResult
        The run.
    window_start : float
        Start of the error window ``[window_start, T]``, s.

    Returns
    -------
    dict
        JSON-ready: scenario, mode, Ts, window, status (with its time and message), wall time
        and, per channel, ``rmse`` and ``max_error`` of ``y - r`` over the window (channel
        unit), ``peak_u`` (max ``|u|``, input unit), ``settling_time`` (s, 2 % band of max ``|r|``;
        None if not settled) and ``floor_fraction`` per step (share of samples with G^ on its
        floor g_min). Error figures are None for a run that did not finish (diverged or stalled).
    """
    problem = result.problem
    finished = result.status == "ok"
    window = result.t >= window_start
    channels = {}
    step = 0
    for j, chain in enumerate(problem.controller.chains):
        e = result.error[:, j]
        band = SETTLING_BAND * float(np.max(np.abs(result.r[:, j]))) if len(result.t) else 0.0
        ew = e[window]
        floor = [float(np.mean(result.G_hat[:, step + i] <= chain.g_min[i])) if len(result.t) else None
                 for i in range(chain.order)]
        step += chain.order
        channels[chain.name] = {
            "unit": problem.output_units[j],
            "rmse": float(np.sqrt(np.mean(ew ** 2))) if finished and ew.size else None,
            "max_error": float(np.max(np.abs(ew))) if finished and ew.size else None,
            "peak_u": finite_peak(result.u[:, j]),
            "input_unit": problem.input_units[j],
            "settling_time": settling_time(result.t, e, band) if finished and band > 0 else None,
            "floor_fraction": floor,
        }
    return {
        "scenario": problem.name,
        "mode": result.mode,
        "Ts": result.Ts,
        "T": problem.T,
        "window": [window_start, problem.T],
        "status": result.status,
        "status_time": result.status_time,
        "diverged": result.diverged,
        "diverged_at": result.status_time if result.diverged else None,
        "stalled_at": result.status_time if result.status == "stalled" else None,
        "message": result.message,
        "wall_time": result.wall_time,
        "channels": channels,
    }


def _run_label(m: dict) -> str:
    rate = f"{1.0 / m['Ts'] / 1000:g} kHz" if m["Ts"] else "continuous"
    return f"{m['scenario']} {m['mode']} ({rate})" if m["Ts"] else f"{m['scenario']} continuous"


def format_table(metrics: list[dict]) -> str:
    """The runs' table, one row per run and channel (``nnbs simulate`` and ``nnbs demo``).

    Parameters
    ----------
    metrics : list of dict
        :func:`compute_metrics` of each run.

    Returns
    -------
    str
        Markdown.
    """
    header = ("run", "status", "channel", "RMSE [2,T]", "max abs err [2,T]", "peak abs u",
              "settling 2 % (s)", "G^ on floor (step 1/2...)", "wall (s)")
    rows = []
    for m in metrics:
        status = m["status"] if m["status"] == "ok" else f"{m['status']} at t={m['status_time']:.4g} s"
        for name, c in m["channels"].items():
            floor = "/".join(MISSING if f is None else f"{100 * f:.0f}%" for f in c["floor_fraction"])
            rows.append((_run_label(m), status, name, f"{cell(c['rmse'], '.2e')} {c['unit']}",
                         f"{cell(c['max_error'], '.2e')} {c['unit']}", f"{cell(c['peak_u'])} {c['input_unit']}",
                         cell(c["settling_time"]), floor, f"{m['wall_time']:.1f}"))
    return markdown_table(header, rows)
