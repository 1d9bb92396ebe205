"""Tracking metrics of a :class:`~nnbs.sim.results.SimulationResult` (per channel)."""
from __future__ import annotations

import numpy as np

__all__ = ["SETTLING_BAND", "compute_metrics", "format_table", "settling_time"]

#: Settling band: ``|e| <= SETTLING_BAND * max_t |r_j(t)|`` (2 %).
SETTLING_BAND = 0.02


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> float | None:
    """First time after which ``|e|`` stays within ``band``; None if it never settles."""
    outside = np.flatnonzero(np.abs(e) > band)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return None
    return float(t[outside[-1] + 1])


def _peak(u: np.ndarray) -> float | None:
    """Largest finite ``|u|`` (None when there is none: an empty or all non-finite record)."""
    finite = np.abs(u[np.isfinite(u)])
    return float(finite.max()) if finite.size else None


def compute_metrics(result, window_start: float = 2.0) -> dict:
    """Metrics of ``result``: run ``status`` and, per channel, ``rmse`` and ``max_error`` of
    ``y - r`` over ``t in [window_start, T]`` (channel unit), ``peak_u`` (max |u|, input unit),
    ``settling_time`` (s, 2 % band of max |r|; None if not settled) and ``floor_fraction`` per
    step (fraction of samples with G^ on its floor g_min). Error figures are None for a run
    that did not finish (diverged or stalled)."""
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
            "peak_u": _peak(result.u[:, j]),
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


def _num(value, fmt: str = ".2e") -> str:
    return "-" if value is None else format(value, fmt)


def format_table(metrics: list[dict]) -> str:
    """A plain-text table, one row per run and channel (Markdown-compatible)."""
    header = ("| run | status | channel | RMSE [2,T] | max abs err [2,T] | peak abs u | "
              "settling 2 % (s) | G^ on floor (step 1/2...) | wall (s) |")
    lines = [header, "|" + "---|" * 9]
    for m in metrics:
        status = m["status"] if m["status"] == "ok" else f"{m['status']} at t={m['status_time']:.4g} s"
        for name, c in m["channels"].items():
            floor = "/".join("-" if f is None else f"{100 * f:.0f}%" for f in c["floor_fraction"])
            lines.append(
                f"| {_run_label(m)} | {status} | {name} | {_num(c['rmse'])} {c['unit']} | "
                f"{_num(c['max_error'])} {c['unit']} | {_num(c['peak_u'], '.3g')} {c['input_unit']} | "
                f"{_num(c['settling_time'], '.3g')} | {floor} | {m['wall_time']:.1f} |")
    return "\n".join(lines)
