"""Problem variants of the claims study, each derived from the problem's scenario by a plain-data
edit (:func:`nnbs.scenarios.origin.derive`: exactly what editing the scenario file gives), and
one batch runner: all runs go through the compiled fast path
(:func:`nnbs.sim.fast.simulate_batch`)."""
from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from nnbs.problem import Problem
from nnbs.scenarios.origin import derive
from nnbs.sim.fast import simulate_batch

__all__ = ["edit", "with_horizon", "regulation", "perturbed_start", "learning_off", "scale_floors",
           "set_rates", "scale_deadzones", "run_metrics", "rmse_row", "finite"]


def edit(problem: Problem, name: str, change: Callable[[dict], None]) -> Problem:
    """The problem of ``problem``'s scenario after an edit, named ``name``.

    Parameters
    ----------
    problem : Problem
        A problem made from a scenario.
    name : str
        The variant's name.
    change : callable
        ``change(data)`` edits the scenario's dict (the TOML layout) in place.

    Returns
    -------
    Problem
        The variant (its scenario validated).
    """
    def renamed(data: dict) -> None:
        change(data)
        data["name"] = name
    return derive(problem, renamed, f"{problem.name} -> {name}", "the claims study")


def with_horizon(problem: Problem, T: float, Ts: float | None = None) -> Problem:
    """``problem`` with horizon ``T`` and, if given, sample time ``Ts``.

    Parameters
    ----------
    problem : Problem
        A problem made from a scenario.
    T : float
        Horizon, s.
    Ts : float, optional
        Sample time, s.

    Returns
    -------
    Problem
        The variant (its scenario validated).
    """
    def change(d: dict) -> None:
        d["simulation"]["T"] = float(T)
        if Ts is not None:
            d["simulation"]["Ts"] = float(Ts)
    return edit(problem, problem.name, change)


def regulation(problem: Problem) -> Problem:
    """``problem`` regulating to hover: references and disturbances zero (the decay experiment).

    Parameters
    ----------
    problem : Problem
        A problem made from a scenario.

    Returns
    -------
    Problem
        The variant (its scenario validated).
    """
    def change(d: dict) -> None:
        for ch in d["channel"]:
            ch["reference"], ch["disturbance"] = {}, {}
    return edit(problem, f"{problem.name}-regulation", change)


def perturbed_start(problem: Problem, offsets: Sequence[float]) -> Problem:
    """``problem`` started with output ``j`` at ``offsets[j]`` above its reference, rates zero
    (the scenario's references are zero at t = 0).

    Parameters
    ----------
    problem : Problem
        A quadrotor problem made from a scenario.
    offsets : sequence of float
        One per channel, channel units (m, rad).

    Returns
    -------
    Problem
        The variant (its scenario validated).
    """
    def change(d: dict) -> None:
        x0 = list(d["simulation"]["x0"])
        for j, e in enumerate(offsets):
            x0[2 * j] = float(x0[2 * j]) + float(e)
        d["simulation"]["x0"] = x0
    return edit(problem, problem.name, change)


def learning_off(problem: Problem) -> Problem:
    """Adaptation off: ``beta = xi = 0`` on every step, so the weights stay at ``w0``, whose
    node weights a scenario always starts at zero: only the floors and the feed-forward (the
    bias weights of ``w0``) act.

    Parameters
    ----------
    problem : Problem
        A problem made from a scenario.

    Returns
    -------
    Problem
        The variant (its scenario validated).
    """
    def change(d: dict) -> None:
        for ch in d["channel"]:
            ch["beta"], ch["xi"] = [0.0] * len(ch["K"]), [0.0] * len(ch["K"])
    return edit(problem, "learning_off", change)


def scale_floors(problem: Problem, factor: float, name: str) -> Problem:
    """``g_min`` times ``factor`` on every step, with the initial bias weights scaled alike (so
    ``G^(0) = g_min`` and the feed-forward ``F^/G^`` of ``w0`` are unchanged).

    Parameters
    ----------
    problem : Problem
        A problem made from a scenario.
    factor : float
        The factor.
    name : str
        The variant's name.

    Returns
    -------
    Problem
        The variant (its scenario validated).
    """
    def change(d: dict) -> None:
        for ch in d["channel"]:
            for key in ("g_min", "w0_bias", "v0_bias"):
                ch[key] = [factor * float(v) for v in ch[key]]
    return edit(problem, name, change)


def set_rates(problem: Problem, name: str, *, xi: float | None = None, beta: float | None = None) -> Problem:
    """Adaptation rates ``xi`` (V, F^) and/or ``beta`` (W, G^) set on every step.

    Parameters
    ----------
    problem : Problem
        A problem made from a scenario.
    name : str
        The variant's name.
    xi, beta : float, optional
        The rates (None: unchanged).

    Returns
    -------
    Problem
        The variant (its scenario validated).
    """
    def change(d: dict) -> None:
        for ch in d["channel"]:
            for key, value in (("xi", xi), ("beta", beta)):
                if value is not None:
                    ch[key] = [float(value)] * len(ch["K"])
    return edit(problem, name, change)


def scale_deadzones(problem: Problem, name: str, slope: float = 1.0, breakpoint: float = 1.0) -> Problem:
    """Dead-zone slopes ``s_r, s_l`` times ``slope`` and breakpoints ``h_r, h_l`` times
    ``breakpoint`` on every channel; the controller (including ``w0``) untouched.

    Parameters
    ----------
    problem : Problem
        A problem made from a scenario.
    name : str
        The variant's name.
    slope, breakpoint : float
        The factors.

    Returns
    -------
    Problem
        The variant (its scenario validated).
    """
    def change(d: dict) -> None:
        for ch in d["channel"]:
            dz = ch["deadzone"]
            dz["s_r"], dz["s_l"] = slope * dz["s_r"], slope * dz["s_l"]
            dz["h_r"], dz["h_l"] = breakpoint * dz["h_r"], breakpoint * dz["h_l"]
    return edit(problem, name, change)


def run_metrics(problems: Sequence[Problem], threads: int = 2, keep: bool = False) -> list[Any]:
    """Run ``problems`` on the fast path (one compiled loop per structure, a threaded batch).

    Parameters
    ----------
    problems : sequence of Problem
        The runs.
    threads : int
        C threads of the batch.
    keep : bool
        Return the full results instead of their metrics.

    Returns
    -------
    list
        One metrics dict (or :class:`~nnbs.sim.results.SimulationResult`) per problem.
    """
    collect = None if keep else (lambda r: r.metrics())
    return simulate_batch(list(problems), threads=threads, collect=collect)


def rmse_row(metrics: dict) -> dict:
    """The ablation record of one run's metrics.

    Parameters
    ----------
    metrics : dict
        :meth:`~nnbs.sim.results.SimulationResult.metrics` of the run.

    Returns
    -------
    dict
        ``{rmse: {channel: value or None}, status, T}``.
    """
    return {"rmse": {name: c["rmse"] for name, c in metrics["channels"].items()},
            "status": metrics["status"], "T": metrics["T"]}


def finite(values) -> bool:
    """True when every value is a finite number (None counts as not finite).

    Parameters
    ----------
    values : iterable of float or None
        The values.

    Returns
    -------
    bool
    """
    return all(v is not None and np.isfinite(v) for v in values)
