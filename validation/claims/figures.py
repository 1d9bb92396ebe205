"""Figures of the claims study (matplotlib, Agg): one function per figure, each returning it
(the result's ``save`` writes them)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from nnbs.sim.figures import legend_outside, plain_log_axis  # noqa: E402

from .verdicts import DEADZONE_RMSE_FACTOR  # noqa: E402

__all__ = ["plot_decay", "plot_ablations", "plot_deadzone", "plot_uub"]


def plot_decay(plot: dict) -> Figure:
    """The decay test, paper's laws (solid) against the finite-time option (dashed): error
    envelopes (log) against t and the local decay rate against the error level (log-log: flat
    = exponential, slope gamma - 1 = finite time), both from the largest start; and the time to
    the band against the initial error.

    Parameters
    ----------
    plot : dict
        The claim's plot data (``plot`` of :class:`~nnbs.claims.Claim`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    runs, names = plot["runs"], plot["names"]
    channels = list(runs["paper"]["fits"])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    t_end = 0.0
    for key, style, label in (("paper", "-", names[0]), ("option", "--", names[1])):
        for j, c in enumerate(channels):
            color, tag = f"C{j}", f"{c}, {label}"
            fits = runs[key]["fits"][c]
            if c in runs[key]["curves"]:
                t, e = runs[key]["curves"][c]
                axes[0].semilogy(t, np.maximum(np.maximum.accumulate(e[::-1])[::-1], 1e-9), style,
                                 color=color, label=tag)
            if fits and len(fits[-1].levels) > 1:
                fit = fits[-1]
                t_end = max(t_end, fit.times[-1])
                mids, rates = fit.rates()
                axes[1].loglog(mids, rates, style, marker="o", ms=3, color=color, label=tag)
            pts = [(o[j], tb) for o, tb in zip(runs[key]["offsets"], runs[key]["times"][c]) if tb is not None]
            if pts:
                axes[2].semilogx(*zip(*pts), style, marker="o", color=color, label=tag)
    axes[0].set_xlim(0, 1.5 * t_end if t_end > 0 else None)
    axes[0].set(xlabel="t (s)", ylabel="max_{s>=t} |e(s)| (m, rad)", title="error envelope, largest start")
    axes[1].set(xlabel="error level (m, rad)", ylabel="decay rate -d ln|e|/dt (1/s)",
                title="rate against level: flat = exponential")
    axes[2].set(xlabel="initial error (m, rad)", ylabel="time to the band (s)",
                title="time to the band against the initial error")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[1].get_legend_handles_labels()
    legend_outside(axes[2], handles=handles, labels=labels)
    return fig


def plot_ablations(plot: dict) -> Figure:
    """RMSE per channel of every ablation, relative to the scenario's own (log scale).

    Parameters
    ----------
    plot : dict
        The claim's plot data (``plot`` of :class:`~nnbs.claims.Claim`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    ablations, ref = plot["ablations"], plot["paper"]
    names = list(ablations)
    channels = list(ref)
    fig, ax = plt.subplots(figsize=(11, 4))
    width = 0.8 / len(channels)
    for j, c in enumerate(channels):
        values = [ablations[n]["rmse"][c] / ref[c] if ablations[n]["rmse"][c] else np.nan for n in names]
        ax.bar(np.arange(len(names)) + (j - len(channels) / 2 + 0.5) * width, values, width, label=c)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(names)), names, rotation=30, ha="right")
    ax.set(ylabel="RMSE / RMSE of the scenario", title="ablations (missing bar: run failed)")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_deadzone(plot: dict) -> Figure:
    """Worst-channel RMSE / nominal against the dead-zone scale factor (slopes and breakpoints).

    Parameters
    ----------
    plot : dict
        The claim's plot data (``plot`` of :class:`~nnbs.claims.Claim`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    sweep, nominal = plot["sweep"], plot["nominal"]
    fig, ax = plt.subplots(figsize=(6, 4))
    ys_all = [DEADZONE_RMSE_FACTOR]
    for kind, marker in (("slope", "o"), ("breakpoint", "s")):
        rows = sorted((r["factor"], r) for n, r in sweep.items() if n.startswith(kind))
        xs = [1.0] + [f for f, _ in rows]
        ys = [1.0] + [max(r["rmse"][c] / nominal[c] for c in nominal) if r["status"] == "ok"
                      and all(r["rmse"].values()) else np.nan for _, r in rows]
        ys_all += ys
        order = np.argsort(xs)
        ax.loglog(np.array(xs)[order], np.array(ys)[order], marker=marker, label=f"{kind}s scaled")
        for f, r in rows:
            if r["status"] != "ok":
                ax.axvline(f, color="r", ls=":", lw=1)
    ax.axhline(DEADZONE_RMSE_FACTOR, color="k", ls="--", lw=0.8, label=f"failure: > {DEADZONE_RMSE_FACTOR:g}x")
    plain_log_axis(ax, np.array(ys_all))
    ax.set(xlabel="scale factor", ylabel="worst-channel RMSE / nominal",
           title="dead-zone sweep, controller untouched (red dotted: diverged)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_uub(plot: dict) -> Figure:
    """Theorem 4's bound against the measured error, per channel (log scale).

    Parameters
    ----------
    plot : dict
        The claim's plot data (``plot`` of :class:`~nnbs.claims.Claim`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    bounds = plot["bounds"]
    fig, ax = plt.subplots(figsize=(6, 4))
    x = np.arange(len(bounds))
    ax.bar(x - 0.2, [b.measured for b in bounds], 0.4, label="measured max |(z1, z2)|, [T/2, T]")
    ax.bar(x + 0.2, [b.bound_half for b in bounds], 0.4, label="bound from (28)")
    plain_log_axis(ax, np.array([v for b in bounds for v in (b.measured, b.bound_half)]))
    ax.set_xticks(x, [b.channel for b in bounds])
    ax.set(title="Theorem 4: bound against measurement", ylabel="|(z1, z2)| (channel units)")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    legend_outside(ax)
    return fig
