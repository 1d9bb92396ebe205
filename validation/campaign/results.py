"""The result of a campaign: one row per run (the values used and the run's metrics), with
``to_dict()``, ``summary()`` (success rate, RMSE percentiles, worst runs, Spearman sensitivity),
the ``runs.csv`` rows, ``report()`` (Markdown), ``plot()`` (figures) and ``save(dir)``."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nnbs.sim.fast.horizon import FAILURES, METRIC_FIELDS

__all__ = ["CampaignResult", "PERCENTILES", "WORST"]

PERCENTILES = (50, 90, 99)   #: RMSE percentiles of the summary (plus the max)
WORST = 10                   #: worst runs listed in the summary


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` (n,). scipy.stats is imported here, not at
    the top: it takes about 1 s, which every process importing the campaign (a Dask worker, each
    CLI command) would pay without ever summarising."""
    from scipy.stats import spearmanr
    return float(spearmanr(x, y).statistic)


def _num(v: float) -> float | None:
    return None if not math.isfinite(v) else float(v)


@dataclass(eq=False)
class CampaignResult:
    """The result of a campaign: one row per run.

    Parameters
    ----------
    scenario : str
        The problem's name.
    seed : int
        The campaign's seed.
    keys : list of str
        The varied dotted keys.
    values : numpy.ndarray
        (runs, keys): the values used, the fields' units.
    metrics : numpy.ndarray
        (runs, nm): the columns of :data:`nnbs.sim.fast.horizon.METRIC_FIELDS`.
    channels : list of str
        Per chain.
    steps : list of str
        ``<chain>.<step>`` per controller step.
    units, input_units : tuple of str
        Per chain.
    Ts, T : float
        Sample time and horizon of every run, s (``diverged_at`` is a sample index).
    window : (float, float)
        The metrics window, s.
    wall_time : float
        s.
    engine : str
        The engine's description.
    spec : dict
        The spec as plain data.
    """

    scenario: str
    seed: int
    keys: list[str]
    values: np.ndarray
    metrics: np.ndarray
    channels: list[str]
    steps: list[str]
    units: tuple[str, ...]
    input_units: tuple[str, ...]
    Ts: float
    T: float
    window: tuple[float, float]
    wall_time: float = 0.0
    engine: str = ""
    spec: dict = field(default_factory=dict)

    # -- columns -----------------------------------------------------------------------------
    @property
    def runs(self) -> int:
        """Number of runs."""
        return len(self.values)

    def _column(self, name: str, j: int = 0) -> np.ndarray:
        sizes = {"1": 1, "nr": len(self.channels), "nu": len(self.input_units), "nsteps": len(self.steps)}
        start = 0
        for field_name, size in METRIC_FIELDS:
            if field_name == name:
                return self.metrics[:, start + j]
            start += sizes[size]
        raise KeyError(name)

    @property
    def ok(self) -> np.ndarray:
        """(runs,) True for the runs that finished (neither diverged nor non-finite)."""
        return self._column("diverged_at") < 0

    def status(self) -> list[str]:
        """How each run ended.

        Returns
        -------
        list of str
            Per run "ok", "diverged" (a state beyond the divergence bound) or "non-finite".
        """
        return [FAILURES[int(c)] for c in self._column("failure")]

    def rmse(self, channel: str) -> np.ndarray:
        """RMSE over the window per run (NaN for runs that did not finish).

        Parameters
        ----------
        channel : str
            One of ``channels``.

        Returns
        -------
        numpy.ndarray
            (runs,), the channel's unit.
        """
        return self._column("rmse", self.channels.index(channel))

    def diverged_at(self) -> list[float | None]:
        """When each run failed.

        Returns
        -------
        list of float or None
            Per run the time it diverged or became non-finite, s (None for runs that finished).
        """
        k = self._column("diverged_at")
        return [None if v < 0 else float(np.float64(int(v)) * self.Ts) for v in k]

    def header(self) -> list[str]:
        """The ``runs.csv`` columns.

        Returns
        -------
        list of str
            run, seed, the varied keys, status, diverged_at and per channel rmse, max_error, peak_u.
        """
        return (["run", "seed", *self.keys, "status", "diverged_at"]
                + [f"{m}.{c}" for c in self.channels for m in ("rmse", "max_error", "peak_u")])

    def rows(self):
        """The ``runs.csv`` rows.

        Yields
        ------
        list of str
            One row per run, the columns of :meth:`header` (floats as ``repr``: they read back
            exactly; "" for a missing figure).
        """
        at, status = self.diverged_at(), self.status()
        fmt = lambda v: "" if not math.isfinite(v) else repr(float(v))   # noqa: E731
        for k in range(self.runs):
            row = [str(k), str(self.seed), *(repr(float(v)) for v in self.values[k]),
                   status[k], "" if at[k] is None else repr(at[k])]
            for j in range(len(self.channels)):
                row += [fmt(self._column("rmse", j)[k]), fmt(self._column("max_error", j)[k]),
                        fmt(self._column("peak_u", j)[k])]
            yield row

    # -- summary -----------------------------------------------------------------------------
    def sensitivity(self) -> dict[str, dict[str, float | None]]:
        """The Spearman rank correlation of each varied key with each channel's RMSE (finished runs only).

        Returns
        -------
        dict of str to dict of str to float or None
            Key -> channel -> correlation (None when undefined, e.g. a constant column).
        """
        ok = self.ok
        out = {}
        for i, key in enumerate(self.keys):
            out[key] = {}
            for c in self.channels:
                x, y = self.values[ok, i], self.rmse(c)[ok]
                rho = np.nan
                if ok.sum() > 2 and np.ptp(x) > 0 and np.ptp(y) > 0:
                    rho = _spearman(x, y)
                out[key][c] = _num(rho)
        return out

    def failure_sensitivity(self) -> dict[str, float | None]:
        """The Spearman rank correlation of each varied key with divergence (1 diverged, 0 finished).

        Returns
        -------
        dict of str to float or None
            Key -> correlation (None without failures or for a constant column).
        """
        failed = (~self.ok).astype(float)
        out = {}
        for i, key in enumerate(self.keys):
            x = self.values[:, i]
            ok = 0 < failed.sum() < self.runs and np.ptp(x) > 0
            out[key] = _num(_spearman(x, failed)) if ok else None
        return out

    def worst(self, n: int = WORST) -> list[int]:
        """Run indices of the worst runs: failed ones first (earliest first), then by the largest
        RMSE relative to that channel's median.

        Parameters
        ----------
        n : int
            How many.

        Returns
        -------
        list of int
        """
        ok = self.ok
        score = np.zeros(self.runs)
        for c in self.channels:
            r = self.rmse(c)
            med = np.median(r[ok]) if ok.any() else 1.0
            score = np.maximum(score, np.where(ok, r / (med if med > 0 else 1.0), 0.0))
        div = self._column("diverged_at")
        order = sorted(range(self.runs), key=lambda k: (ok[k], div[k] if not ok[k] else -score[k], k))
        return order[:n]

    def summary(self) -> dict:
        """The campaign's figures (``summary.json``; :meth:`report` prints them).

        Returns
        -------
        dict
            Success rate, RMSE percentiles (50/90/99/max) per channel, peak ``|u|`` and G^-on-floor
            share, the worst runs with their values, the Spearman ranking of the varied keys (by
            their correlation with the RMSE of finished runs, and with divergence), wall time and
            throughput.
        """
        ok = self.ok
        channels = {}
        for j, c in enumerate(self.channels):
            r = self.rmse(c)[ok]
            pct = {f"p{q}": _num(np.percentile(r, q)) if r.size else None for q in PERCENTILES}
            channels[c] = {"unit": self.units[j], "rmse": {**pct, "max": _num(r.max()) if r.size else None},
                           "peak_u_max": _num(np.max(self._column("peak_u", j))),
                           "input_unit": self.input_units[j]}
        floor = {s: _num(np.mean(self._column("floor_fraction", i))) for i, s in enumerate(self.steps)}
        sens = self.sensitivity()
        ranking = sorted(self.keys, key=lambda k: -max((abs(v) for v in sens[k].values() if v is not None),
                                                      default=-1.0))
        failure = self.failure_sensitivity()
        failure_ranking = sorted((k for k in self.keys if failure[k] is not None), key=lambda k: -abs(failure[k]))
        at, status = self.diverged_at(), self.status()
        worst = [{"run": k, "status": status[k], "diverged_at": at[k],
                  "values": {key: float(self.values[k, i]) for i, key in enumerate(self.keys)},
                  "rmse": {c: _num(self.rmse(c)[k]) for c in self.channels}} for k in self.worst()]
        return {"scenario": self.scenario, "runs": self.runs, "seed": self.seed,
                "succeeded": int(ok.sum()), "success_rate": float(ok.mean()) if self.runs else None,
                "window": list(self.window), "T": self.T, "Ts": self.Ts, "channels": channels,
                "floor_fraction_mean": floor, "worst": worst, "sensitivity": sens,
                "sensitivity_ranking": ranking, "failure_sensitivity": failure,
                "failure_ranking": failure_ranking, "wall_time": self.wall_time,
                "runs_per_second": self.runs / self.wall_time if self.wall_time > 0 else None,
                "engine": self.engine}

    def to_dict(self) -> dict:
        """Everything as plain data.

        Returns
        -------
        dict
            The spec, the summary, the header and every run's row.
        """
        return {"spec": self.spec, "summary": self.summary(), "header": self.header(),
                "rows": [list(r) for r in self.rows()]}

    def report(self) -> str:
        """``summary.md``: :meth:`summary` as Markdown (:func:`~nnbs.campaign.report.summary_markdown`).

        Returns
        -------
        str
        """
        from .report import summary_markdown
        return summary_markdown(self.summary())

    def plot(self) -> dict:
        """The campaign figures (:func:`~nnbs.campaign.figures.campaign_figures`).

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            File name -> figure.
        """
        from .figures import campaign_figures
        return campaign_figures(self)

    def save(self, out_dir, figures: bool = True) -> list[Path]:
        """Write ``runs.csv``, ``summary.json`` (the spec and :meth:`summary`), ``summary.md``
        (:meth:`report`) and, with ``figures``, the figures of :meth:`plot` (PNG) into
        ``out_dir``, all or nothing.

        Parameters
        ----------
        out_dir : str or os.PathLike
            The campaign's folder (created if needed).
        figures : bool
            Also the figures.

        Returns
        -------
        list of pathlib.Path
            runs.csv, summary.json, summary.md, then the PNGs.
        """
        from nnbs.codegen.files import json_bytes, write_files_atomic
        from nnbs.sim.figures import png_files

        from .report import runs_csv, summary_markdown
        out, summary = Path(out_dir), self.summary()
        files = {out / "runs.csv": runs_csv(self.header(), self.rows()).encode(),
                 out / "summary.json": json_bytes({"spec": self.spec, **summary}),
                 out / "summary.md": (summary_markdown(summary) + "\n").encode()}
        return write_files_atomic({**files, **(png_files(self.plot(), out) if figures else {})})
