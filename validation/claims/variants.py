"""Scenario variants of the claims study (pure data edits of a scenario's dict) and one batch runner.

Every variant is a validated :class:`~nnbs.scenarios.schema.Scenario`, so a variant is
exactly what a user would get by editing the TOML file; all runs go through the compiled fast
path (:func:`nnbs.sim.fast.simulate_batch`)."""
from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from nnbs.scenarios.build import build_problem
from nnbs.scenarios.schema import Scenario
from nnbs.sim.fast import simulate_batch

__all__ = ["edit", "with_horizon", "regulation", "perturbed_start", "learning_off", "network_off", "scale_floors",
           "set_rates", "scale_deadzones", "without_finite_time", "run_metrics", "rmse_row"]


def edit(sc: Scenario, name: str, change: Callable[[dict], None]) -> Scenario:
    """A validated copy of ``sc`` named ``name`` after ``change(data)`` edits its dict in place."""
    def renamed(data: dict) -> None:
        change(data)
        data["name"] = name
    return sc.edit(renamed, f"{sc.name} -> {name}")


def with_horizon(sc: Scenario, T: float, Ts: float | None = None) -> Scenario:
    """``sc`` with horizon ``T`` (s) and, if given, sample time ``Ts`` (s)."""
    def change(d: dict) -> None:
        d["simulation"]["T"] = float(T)
        if Ts is not None:
            d["simulation"]["Ts"] = float(Ts)
    return edit(sc, sc.name, change)


def regulation(sc: Scenario) -> Scenario:
    """``sc`` regulating to hover: references and disturbances zero (the decay experiment)."""
    def change(d: dict) -> None:
        for ch in d["channel"]:
            ch["reference"], ch["disturbance"] = {}, {}
    return edit(sc, f"{sc.name}-regulation", change)


def perturbed_start(sc: Scenario, offsets: Sequence[float]) -> Scenario:
    """``sc`` started with output ``j`` at ``offsets[j]`` (channel units) above its reference,
    rates zero (the scenario's references are zero at t = 0)."""
    def change(d: dict) -> None:
        x0 = list(d["simulation"]["x0"])
        for j, e in enumerate(offsets):
            x0[2 * j] = float(x0[2 * j]) + float(e)
        d["simulation"]["x0"] = x0
    return edit(sc, sc.name, change)


def learning_off(sc: Scenario) -> Scenario:
    """Adaptation off: ``beta = xi = 0`` on every step (the weights stay at ``w0``)."""
    def change(d: dict) -> None:
        for ch in d["channel"]:
            ch["beta"], ch["xi"] = [0.0] * len(ch["K"]), [0.0] * len(ch["K"])
    return edit(sc, "learning_off", change)


def network_off(sc: Scenario) -> Scenario:
    """Only the floors and the feed-forward act: learning off from ``w0``, whose node weights a
    scenario file always starts at zero (only bias entries are settable), so for a scenario file
    this equals :func:`learning_off`; kept as its own row of the ablations."""
    return edit(learning_off(sc), "network_off", lambda d: None)


def scale_floors(sc: Scenario, factor: float, name: str) -> Scenario:
    """``g_min`` times ``factor`` on every step, with the initial bias weights scaled alike (so
    ``G^(0) = g_min`` and the feed-forward ``F^/G^`` of ``w0`` are unchanged)."""
    def change(d: dict) -> None:
        for ch in d["channel"]:
            for key in ("g_min", "w0_bias", "v0_bias"):
                ch[key] = [factor * float(v) for v in ch[key]]
    return edit(sc, name, change)


def set_rates(sc: Scenario, name: str, *, xi: float | None = None, beta: float | None = None) -> Scenario:
    """Adaptation rates ``xi`` (V, F^) and/or ``beta`` (W, G^) set on every step."""
    def change(d: dict) -> None:
        for ch in d["channel"]:
            for key, value in (("xi", xi), ("beta", beta)):
                if value is not None:
                    ch[key] = [float(value)] * len(ch["K"])
    return edit(sc, name, change)


def scale_deadzones(sc: Scenario, name: str, slope: float = 1.0, breakpoint: float = 1.0) -> Scenario:
    """Dead-zone slopes ``s_r, s_l`` times ``slope`` and breakpoints ``h_r, h_l`` times
    ``breakpoint`` on every channel; the controller (including ``w0``) untouched."""
    def change(d: dict) -> None:
        for ch in d["channel"]:
            dz = ch["deadzone"]
            dz["s_r"], dz["s_l"] = slope * dz["s_r"], slope * dz["s_l"]
            dz["h_r"], dz["h_l"] = breakpoint * dz["h_r"], breakpoint * dz["h_l"]
    return edit(sc, name, change)


def without_finite_time(sc: Scenario) -> Scenario:
    """``sc`` with the finite-time option removed from every channel."""
    def change(d: dict) -> None:
        for ch in d["channel"]:
            ch.pop("finite_time", None)
    return edit(sc, sc.name, change)


def run_metrics(scenarios: Sequence[Scenario], threads: int = 2, keep: bool = False) -> list[Any]:
    """Run ``scenarios`` on the fast path; returns their metrics dicts, or the results when
    ``keep`` (full trajectories)."""
    collect = None if keep else (lambda r: r.metrics())
    return simulate_batch([build_problem(sc) for sc in scenarios], threads=threads, collect=collect)


def rmse_row(metrics: dict) -> dict:
    """``{rmse: {channel: value or None}, status, T}`` of one run's metrics (the ablation record)."""
    return {"rmse": {name: c["rmse"] for name, c in metrics["channels"].items()},
            "status": metrics["status"], "T": metrics["T"]}


def finite(values) -> bool:
    """True when every value is a finite number (None counts as not finite)."""
    return all(v is not None and np.isfinite(v) for v in values)
