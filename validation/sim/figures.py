"""Figures in the paper's layout: Fig. 2 outputs vs references, Fig. 3 tracking errors, Fig. 4
control inputs, plus the G^ estimates against their floors and the weight norms (matplotlib
figures, drawn to no file); and the one way every result renders its figures to PNG files
(:func:`figure_png`, :func:`save_figure`, :func:`png_files`)."""
from __future__ import annotations

import io
from pathlib import Path
from typing import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter  # noqa: E402

from nnbs.codegen.files import write_bytes_atomic  # noqa: E402

__all__ = ["figure_png", "save_figure", "png_files", "result_figures", "legend_outside", "plain_log_axis"]

_GREEK = {"phi": r"\phi", "theta": r"\theta", "psi": r"\psi"}


def _tex(name: str) -> str:
    return _GREEK.get(name, name)


def _grid(result, title: str):
    n = len(result.problem.channel_names)
    fig, axes = plt.subplots(n, 1, figsize=(9, 2.1 * n), sharex=True, squeeze=False,
                             layout="constrained")
    fig.suptitle(f"{title}: {_run_title(result)}", fontsize=11)
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    return fig, axes[:, 0]


def _run_title(result) -> str:
    rate = f"sampled at {1 / result.Ts:g} Hz" if result.Ts else "continuous time"
    extra = "" if result.status == "ok" else f", {result.status} at t = {result.status_time:.4g} s"
    return f"scenario {result.problem.name}, {rate}{extra}"


def legend_outside(ax, **kwargs) -> None:
    """The legend to the right of the axes, outside the data (``kwargs`` go to ``ax.legend``)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8, **kwargs)


_NICE = (1.0, 2.0, 5.0)


def plain_log_axis(ax, values: np.ndarray) -> None:
    """Log y axis with ticks at 1, 2, 5 per decade written as plain numbers (0.1, 0.2, 0.5, 1),
    its limits at the ticks just outside the finite positive ``values``, so both ends are labelled."""
    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=_NICE))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())
    v = values[np.isfinite(values) & (values > 0)]
    if v.size:
        ticks = [m * 10.0 ** e for e in range(-15, 16) for m in _NICE]
        lo = max((t for t in ticks if t <= v.min() * (1 + 1e-9)), default=v.min())
        hi = min((t for t in ticks if t >= v.max() * (1 - 1e-9)), default=v.max())
        ax.set_ylim(lo / 1.15, hi * 1.15)


def figure_png(fig: Figure, dpi: int = 110, tight: bool = True) -> bytes:
    """``fig`` rendered as a PNG, then closed.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    dpi : int
        Dots per inch.
    tight : bool
        Crop to the drawn area (``bbox_inches="tight"``).

    Returns
    -------
    bytes
    """
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, **({"bbox_inches": "tight"} if tight else {}))
    plt.close(fig)
    return buffer.getvalue()


def save_figure(fig: Figure, path, dpi: int = 110, tight: bool = True) -> Path:
    """Write ``fig`` to ``path`` as a PNG (:func:`figure_png`), atomically
    (:func:`nnbs.codegen.files.write_bytes_atomic`), and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or os.PathLike
        The file (its folder is created if needed).
    dpi, tight
        As :func:`figure_png`.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return write_bytes_atomic(path, figure_png(fig, dpi, tight))


def png_files(figures: Mapping[str, Figure], out_dir, dpi: int = 110, tight: bool = True) -> dict[Path, bytes]:
    """Every figure rendered (:func:`figure_png`) under its file name in ``out_dir``: the PNG part of
    a result's files for :func:`nnbs.codegen.files.write_files_atomic`.

    Parameters
    ----------
    figures : mapping of str to matplotlib.figure.Figure
        File name -> figure (a result's ``plot()``).
    out_dir : str or os.PathLike
        The folder.
    dpi, tight
        As :func:`figure_png`.

    Returns
    -------
    dict of pathlib.Path to bytes
    """
    out = Path(out_dir)
    return {out / name: figure_png(fig, dpi, tight) for name, fig in figures.items()}


def result_figures(result) -> dict[str, Figure]:
    """The figures of a :class:`~nnbs.sim.results.SimulationResult` in the paper's layout.

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        ``fig2_outputs.png`` (outputs and references), ``fig3_errors.png`` (tracking errors),
        ``fig4_inputs.png`` (command and dead-zone output), ``g_hat.png`` (G^ against its
        floors, log scale) and ``weights.png`` (weight-block norms), one row of axes per channel.
    """
    p, t = result.problem, result.t
    names, units, in_units = p.channel_names, p.output_units, p.input_units
    figures = {}

    fig, axes = _grid(result, "Fig. 2, outputs and references")
    for j, ax in enumerate(axes):
        ax.plot(t, result.y[:, j], label=f"${_tex(names[j])}$")
        ax.plot(t, result.r[:, j], "--", label=f"${_tex(names[j])}_d$")
        ax.set_ylabel(f"${_tex(names[j])}$ ({units[j]})")
        legend_outside(ax)
    figures["fig2_outputs.png"] = fig

    fig, axes = _grid(result, "Fig. 3, tracking errors")
    for j, ax in enumerate(axes):
        ax.plot(t, result.error[:, j])
        ax.set_ylabel(f"$e_{{{_tex(names[j])}}}$ ({units[j]})")
        ax.axhline(0, color="k", lw=0.5)
    figures["fig3_errors.png"] = fig

    fig, axes = _grid(result, "Fig. 4, control inputs")
    for j, ax in enumerate(axes):
        ax.plot(t, result.u[:, j], label="$u$ (command)")
        ax.plot(t, result.Uz[:, j], alpha=0.7, label="$U_z(u)$ (after dead-zone)")
        ax.set_ylabel(f"$u_{j + 1}$ ({in_units[j]})")
        legend_outside(ax)
    figures["fig4_inputs.png"] = fig

    fig, axes = _grid(result, r"$\hat G$ estimates and floors $g_{min}$")
    step = 0
    for j, (ax, chain) in enumerate(zip(axes, p.controller.chains)):
        for i in range(chain.order):
            line, = ax.plot(t, result.G_hat[:, step + i], label=f"$\\hat G_{i + 1}$")
            ax.axhline(chain.g_min[i], color=line.get_color(), ls=":", lw=1,
                       label=f"$g_{{min,{i + 1}}}$ = {chain.g_min[i]:g}")
        plain_log_axis(ax, np.concatenate([result.G_hat[:, step:step + chain.order].ravel(), chain.g_min]))
        step += chain.order
        ax.set_ylabel(f"{names[j]}: $\\hat G$ (-)")
        legend_outside(ax)
    figures["g_hat.png"] = fig

    fig, axes = _grid(result, "weight norms")
    for j, ax in enumerate(axes):
        for b in (b for b in p.controller.layout.blocks if b.chain == j):
            ax.plot(result.t_w, np.linalg.norm(result.w[:, b.slice], axis=1),
                    label=f"$\\|\\hat {b.kind}_{b.step}\\|$")
        ax.set_ylabel(f"{names[j]}: norm (-)")
        legend_outside(ax)
    figures["weights.png"] = fig
    return figures
