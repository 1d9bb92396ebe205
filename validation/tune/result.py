"""The result of ``nnbs tune``: the study's trials, the pick, the held-out comparison and the
nominal runs side by side, with ``to_dict()`` (report.json), ``summary()`` (report.md),
``trials_csv()``, ``plot()`` (matplotlib figures) and ``save(dir)`` (every file at once,
atomically)."""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from nnbs.campaign import CampaignSpec
from nnbs.codegen.files import json_bytes, write_files_atomic
from nnbs.problem import Problem
from nnbs.sim.results import SimulationResult
from nnbs.tables import cell, markdown_table

from .constraints import CONSTRAINT_NAMES
from .gains import Field, GainTarget
from .holdout import HeldOutSide
from .objectives import ObjectiveColumn
from .pick import PICK_RULES
from .spec import TuneSpec
from .study import StudyOutcome
from .trials import TrialRecord

__all__ = ["TuneResult", "FIGURES"]

#: The figure files of :meth:`TuneResult.save`, in :meth:`TuneResult.plot` order.
FIGURES = ("pareto.png", "history.png", "nominal.png")


def _num(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def _g(v: float | None, fmt: str = ".3g") -> str:
    """A table cell: :func:`nnbs.tables.cell`, a non-finite value missing too."""
    return cell(_num(v), fmt)


@dataclass(eq=False)
class TuneResult:
    """What :func:`nnbs.tune.tune` returns.

    Parameters
    ----------
    problem : Problem
        The nominal problem (the scenario's gains, its horizon).
    tuned : Problem
        The same with the chosen gains.
    spec : TuneSpec
        The ``[tune]`` table.
    campaign : CampaignSpec
        The tuning campaign (its runs are every trial's).
    holdout_campaign : CampaignSpec
        The held-out campaign.
    horizon : float
        T of the tuning runs, s.
    targets : list of GainTarget
        The searched keys.
    cols : list of ObjectiveColumn
        The objectives.
    study : StudyOutcome
        The trials and the scenario's gains on the tuning runs.
    chosen : TrialRecord
        The picked trial.
    chosen_feasible : bool
        It meets the constraints (False: no trial did, it was picked among all).
    values : dict
        ``(channel index, field, step) -> value`` of the picked trial.
    held_out : (HeldOutSide, HeldOutSide)
        The scenario's gains and the tuned ones on the held-out runs.
    nominal : (SimulationResult, SimulationResult)
        The nominal run of both, full horizon.
    tuned_text : str
        ``tuned.toml``.
    engine : str
        The engine's description.
    load : (float, float)
        1-minute load average before and after the study.
    cpu_time : float
        CPU seconds of this process during the study (its C threads included; Dask workers not).
    """

    problem: Problem
    tuned: Problem
    spec: TuneSpec
    campaign: CampaignSpec
    holdout_campaign: CampaignSpec
    horizon: float
    targets: list[GainTarget]
    cols: list[ObjectiveColumn]
    study: StudyOutcome
    chosen: TrialRecord
    chosen_feasible: bool
    values: dict[Field, float]
    held_out: tuple[HeldOutSide, HeldOutSide]
    nominal: tuple[SimulationResult, SimulationResult]
    tuned_text: str
    engine: str
    load: tuple[float, float]
    cpu_time: float

    @property
    def evaluated(self) -> list[TrialRecord]:
        """The trials that have objectives, in number order."""
        return [r for r in self.study.trials if r.values is not None]

    # -- trials.csv --------------------------------------------------------------------------
    def trials_header(self) -> list[str]:
        """The trials.csv columns: trial, state, feasible, each searched key, each objective,
        the constraint values."""
        return (["trial", "state", "feasible", *(t.key for t in self.targets), *(c.label for c in self.cols),
                 *CONSTRAINT_NAMES])

    def trials_rows(self):
        """The trials.csv rows as strings (floats as ``repr``: they read back exactly)."""
        fmt = lambda v: "" if v is None else repr(float(v))   # noqa: E731
        for r in self.study.trials:
            check = r.check or {}
            yield ([str(r.number), r.state, str(r.feasible).lower(), *(fmt(r.params.get(t.key)) for t in self.targets),
                    *(fmt(v) for v in (r.values or [None] * len(self.cols))),
                    fmt(check.get("spectral_radius")), fmt(check.get("rho_max"))])

    def trials_csv(self) -> str:
        """trials.csv as text."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(self.trials_header())
        writer.writerows(self.trials_rows())
        return buffer.getvalue()

    # -- report ------------------------------------------------------------------------------
    def gains(self) -> list[dict]:
        """Every changed field: ``{"field": "channel.<c>.<key>[i]", "scenario": v, "tuned": v}``."""
        names = self.problem.channel_names
        sc = self.problem.origin.scenario["channel"]
        return [{"field": f"channel.{names[j]}.{key}[{i}]", "scenario": float(sc[j][key][i]), "tuned": float(v)}
                for (j, key, i), v in sorted(self.values.items())]

    def to_dict(self) -> dict:
        """report.json: the settings, the study, the pick and the held-out comparison."""
        feasible = sum(r.feasible for r in self.study.trials)
        scenario_side, tuned_side = self.held_out
        return {
            "scenario": self.problem.name, "tune": self.spec.to_dict(), "campaign": self.campaign.to_dict(),
            "holdout_campaign": self.holdout_campaign.to_dict(), "horizon": self.horizon,
            "objectives": [c.label for c in self.cols],
            "study": {"trials": len(self.study.trials), "feasible": feasible,
                      "resumed_from": self.study.resumed_from, "wall_time": self.study.seconds,
                      "cpu_time": self.cpu_time, "load": list(self.load), "engine": self.engine,
                      "scenario_gains": {"values": [_num(v) for v in self.study.baseline.values],
                                         "check": self.study.baseline.check}},
            "chosen": {"trial": self.chosen.number, "rule": self.spec.pick, "how": PICK_RULES[self.spec.pick],
                       "feasible": self.chosen_feasible, "params": self.chosen.params,
                       "values": [_num(v) for v in self.chosen.values], "gains": self.gains()},
            "held_out": {"scenario": scenario_side.to_dict(self.problem), "tuned": tuned_side.to_dict(self.tuned)},
            "nominal": {label: run.metrics() for label, run in zip(("scenario", "tuned"), self.nominal)},
        }

    def _table(self, held: dict) -> list[str]:
        """The held-out table: one row per figure, the scenario's gains against the tuned ones."""
        a, b = held["scenario"], held["tuned"]
        rows = [("runs finished", f"{a['finished']} / {a['runs']} ({100 * a['success']:.2f} %)",
                 f"{b['finished']} / {b['runs']} ({100 * b['success']:.2f} %)")]
        for c, ch in a["channels"].items():
            for q in ("p50", "p90", "p99"):
                rows.append((f"RMSE {q} {c} ({ch['unit']}), finishing runs", _g(ch[q]), _g(b["channels"][c][q])))
        for c, u in a["inputs"].items():
            for q in ("p99", "max"):
                rows.append((f"peak abs u {q} {c} ({u['unit']})", _g(u[q]), _g(b["inputs"][c][q])))
        la, lb = a["linear"], b["linear"]
        rows += [("spectral radius at Ts (linear, w0)", _g(la["spectral_radius"], ".4g"), _g(lb["spectral_radius"], ".4g")),
                 ("largest rho = K g s Ts / g_min (step)", f"{la['rho_max']:.3g} ({la['worst_step']})",
                  f"{lb['rho_max']:.3g} ({lb['worst_step']})"),
                 ("smallest gain margin (sampled)", _g(a["margins"]["gm_min"], ".4g"), _g(b["margins"]["gm_min"], ".4g")),
                 ("smallest phase margin (sampled, deg)", _g(a["margins"]["pm_min"], ".4g"), _g(b["margins"]["pm_min"], ".4g"))]
        return markdown_table(["", "scenario's gains", "tuned gains"], rows).split("\n")

    def summary(self) -> str:
        """report.md: the study in one paragraph, the held-out table, the tuned gains."""
        d = self.to_dict()
        s, st, hc = self.spec, d["study"], self.holdout_campaign
        searched = ", ".join(f"{t.key} {t.range.kind} [{t.range.low:g}, {t.range.high:g}]" for t in self.targets)
        lines = [f"# nnbs tune: {self.problem.name}", "",
                 f"Study: {st['trials']} trials ({s.sampler}, batches of {s.batch}, seed {s.seed}), each on the same "
                 f"{self.campaign.runs} runs of {self.horizon:g} s (campaign {self.campaign.label}, seed "
                 f"{self.campaign.seed}); objectives {', '.join(c.label for c in self.cols)}; constraints: "
                 f"spectral radius of the linearised sampled loop <= {s.constraints.spectral_radius:g} at Ts = "
                 f"{self.problem.Ts:g} s and rho < {s.constraints.rho:g} on every step; {st['feasible']} of "
                 f"{st['trials']} trials feasible. Searched: {searched}.",
                 f"Study time: {st['wall_time']:.1f} s wall, {st['cpu_time']:.1f} CPU s of this process, load average "
                 f"{self.load[0]:.2f} -> {self.load[1]:.2f}, {self.engine}"
                 + (f" (resumed after {st['resumed_from']} trials)" if st["resumed_from"] else "") + ".",
                 f"Picked: trial {self.chosen.number}, {PICK_RULES[s.pick]}"
                 + ("" if self.chosen_feasible else " (NO trial met the constraints: picked among all trials)") + ".",
                 "", f"Held out: {hc.runs} runs of {self.problem.T:g} s of the same spec with seed {hc.seed} "
                 "(runs the study has not seen), both designs on the same runs:", ""]
        lines += self._table(d["held_out"])
        lines += ["", "Tuned gains:", "", markdown_table(["field", "scenario", "tuned"],
                                                         [(g["field"], f"{g['scenario']:.6g}", f"{g['tuned']:.6g}")
                                                          for g in d["chosen"]["gains"]])]
        lines += [""] + [f"![{Path(f).stem}]({f})" for f in FIGURES]
        return "\n".join(lines) + "\n"

    # -- figures and files -------------------------------------------------------------------
    def plot(self) -> dict:
        """The figures; writes nothing.

        Returns
        -------
        dict of str to matplotlib.figure.Figure
            :data:`FIGURES` -> the Pareto front, the objective history, the nominal runs side by side.
        """
        from .figures import history_figure, nominal_figure, pareto_figure
        return dict(zip(FIGURES, (pareto_figure(self), history_figure(self), nominal_figure(self))))

    def save(self, out_dir, figures: bool = True) -> list[Path]:
        """Write tuned.toml, trials.csv, report.md, report.json and, with ``figures``, the
        figures (PNG) into ``out_dir``, all or nothing; returns the paths.

        Parameters
        ----------
        out_dir : os.PathLike
        figures : bool
            Also the figures of :meth:`plot`.

        Returns
        -------
        list of Path
        """
        from nnbs.sim.figures import png_files
        out = Path(out_dir)
        files = {out / "tuned.toml": self.tuned_text.encode(), out / "trials.csv": self.trials_csv().encode(),
                 out / "report.md": self.summary().encode(),
                 out / "report.json": json_bytes(self.to_dict())}
        return write_files_atomic({**files, **(png_files(self.plot(), out) if figures else {})})
