"""The result of the claims study: rows, ablations, the tuned scenario beside the paper's, with
``to_dict()``, ``summary()`` (the verdict table) and ``.plot(out_dir)``."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from . import figures
from .settings import Claim

__all__ = ["ClaimsResult", "FIGURES"]

#: Figure file -> (claim id it belongs to, plotting function).
FIGURES = {
    "decay.png": ("finite_time", figures.plot_decay),
    "uub.png": ("uub", figures.plot_uub),
    "ablations.png": ("learning", figures.plot_ablations),
    "deadzone.png": ("deadzone_knowledge", figures.plot_deadzone),
}


@dataclass
class ClaimsResult:
    """The result of the claims study.

    Parameters
    ----------
    scenario : str
        The problem's name.
    claims : list of Claim
        One :class:`~nnbs.claims.settings.Claim` per row, in :data:`~nnbs.claims.CLAIM_IDS` order.
    ablations : dict
        Name -> ``{rmse: {channel: value}, status, T}``.
    deadzone : dict
        The dead-zone sweep (the same records plus ``factor``).
    tuned : dict
        The RMSE of the problem and of the tuned one (``{name: record}``).
    settings : dict
        The sizes used (:class:`~nnbs.claims.settings.ClaimsSettings`).
    wall_time : float
        s.
    figure_files : list of str
        Filled by :meth:`plot`.
    """

    scenario: str
    claims: list[Claim]
    ablations: dict
    deadzone: dict
    tuned: dict
    settings: dict
    wall_time: float = 0.0
    figure_files: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """The claims.json content (keys ``claims``, ``ablations``, ...)."""
        claims = []
        for c in self.claims:
            row = c.to_dict()
            row["plots"] = [name for name, (cid, _) in FIGURES.items() if cid == c.id]
            claims.append(row)
        return {"scenario": self.scenario, "claims": claims, "ablations": self.ablations,
                "deadzone_sweep": self.deadzone, "tuned": self.tuned, "settings": self.settings,
                "wall_time": self.wall_time}

    def summary(self) -> str:
        """The verdict table (Markdown) and the tuned-scenario RMSE table."""
        lines = ["| claim | where | experiment | measured | verdict |", "|---|---|---|---|---|"]
        for c in self.claims:
            lines.append(f"| **{c.id}**: {c.claim} | {c.where} | {c.experiment} | {c.measured} | "
                         f"**{c.verdict}**: {c.reason} |")
        names = list(self.tuned)
        channels = list(next(iter(self.tuned.values()))["rmse"]) if self.tuned else []
        lines += ["", "| scenario | status | " + " | ".join(f"RMSE {c} [2,T]" for c in channels) + " |",
                  "|---|---|" + "---|" * len(channels)]
        for n in names:
            row = self.tuned[n]
            cells = ["-" if row["rmse"][c] is None else f"{row['rmse'][c]:.3g}" for c in channels]
            lines.append(f"| {n} | {row['status']} | " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def plot(self, out_dir) -> list[Path]:
        """Write the figures of :data:`FIGURES` (PNG).

        Parameters
        ----------
        out_dir : os.PathLike
            The folder (created if needed).

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        by_id = {c.id: c for c in self.claims}
        paths = []
        for name, (cid, fn) in FIGURES.items():
            claim = by_id.get(cid)
            if claim is not None and claim.plot:
                paths.append(fn(claim.plot, out / name))
        self.figure_files = [p.name for p in paths]
        return paths
