"""The campaign spec: a ``[campaign]`` TOML table (in a scenario file or a file of its own),
validated into a :class:`CampaignSpec` before any run (pure data, like the scenario schema; the
dotted keys are checked against a problem by :mod:`~nnbs.campaign.keys`). Errors read
``<source>: campaign.<field path> = <value>: <rule>``. See README "Robustness"."""
from __future__ import annotations

import os
import pathlib
from dataclasses import dataclass, field
from typing import Any, Mapping

from nnbs.limits import MAX_CAMPAIGN_RUNS
from nnbs.scenarios.rules import MISSING, Invalid, Number, Vector, check_table, read_toml
from nnbs.scenarios.schema import ScenarioError
from nnbs.sim.loop import LoopModel

__all__ = ["CampaignError", "Distribution", "CampaignSpec", "parse_campaign", "load_campaign",
           "campaign_names", "DISTRIBUTIONS", "ACTUATOR_FIELDS"]

#: The folder of the shipped campaign files.
_SHIPPED = pathlib.Path(__file__).parent
#: Distributions of a varied key: a uniform factor on the nominal value, a uniform value, a
#: normal value (clipped to the field's allowed range).
DISTRIBUTIONS = {"scale": "[low, high] (a uniform factor on the nominal value)",
                 "uniform": "[low, high] (a uniform value)",
                 "normal": "[mean, std] (a Gaussian value, clipped to the field's allowed range)"}


class CampaignError(ScenarioError):
    """An invalid campaign spec (a kind of :class:`~nnbs.scenarios.ScenarioError`, so the
    CLI reports it the same way): ``<source>: campaign.<path> = <value>: <rule>``."""


@dataclass(frozen=True)
class Distribution:
    """How a varied key is drawn.

    Parameters
    ----------
    kind : str
        One of :data:`DISTRIBUTIONS`.
    a, b : float
        Its two numbers: ``[low, high]`` (scale: factors on the nominal value; uniform: values)
        or ``[mean, std]`` (normal).
    """

    kind: str
    a: float
    b: float

    def to_dict(self) -> dict:
        """``{kind: [a, b]}``, the TOML layout."""
        return {self.kind: [self.a, self.b]}


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign (:func:`parse_campaign`).

    Parameters
    ----------
    runs : int
        Closed loops; run k draws its values and its noise from ``(seed, k)`` alone.
    seed : int
        The key of every run's streams.
    vary : tuple of (str, Distribution)
        ``(dotted key, distribution)`` in file order.
    loop : LoopModel
        The sensor and actuator models of every run.
    window_start : float
        Start of the metrics window ``[window_start, T]``, s.
    chunk : int
        Runs per task of an engine.
    source : str
        Where the spec came from (a file's path), named in error messages.
    """

    runs: int
    seed: int = 0
    vary: tuple[tuple[str, Distribution], ...] = ()
    loop: LoopModel = LoopModel()
    window_start: float = 2.0
    chunk: int = 250
    source: str = field(default="<campaign>", compare=False)

    @property
    def label(self) -> str:
        """How a report names the campaign: a shipped one by its name (``"paper-robustness"``,
        the same on every machine), any other by its ``source``."""
        path = pathlib.Path(self.source)
        return path.stem if path.suffix == ".toml" and path.parent == _SHIPPED else self.source

    @property
    def keys(self) -> list[str]:
        """The varied dotted keys, in file order."""
        return [k for k, _ in self.vary]

    def to_dict(self) -> dict:
        """Plain data in the TOML layout of the ``[campaign]`` table."""
        out: dict[str, Any] = {"runs": self.runs, "seed": self.seed, "window_start": self.window_start,
                               "chunk": self.chunk, "vary": {k: d.to_dict() for k, d in self.vary}}
        sensor = {"delay_samples": self.loop.delay_samples}
        if self.loop.noise_std is not None:
            sensor["noise_std"] = list(self.loop.noise_std)
        out["sensor"] = sensor
        actuator = {name: list(getattr(self.loop, field)) for name, field in ACTUATOR_FIELDS.items()
                    if getattr(self.loop, field) is not None}
        if actuator:
            out["actuator"] = actuator
        return out


_PAIR = Vector(Number(), 2, "two numbers")
_SENSOR = {"noise_std": (Vector(Number(0.0), note="one standard deviation per state, state units"), None),
           "delay_samples": (Number(0.0, integer=True, note="samples of measurement delay"), 0)}
_ACTUATOR = {"saturation": (Vector(Number(0.0, strict=True), note="|u| limit per input, input units"), None),
             "rate_limit": (Vector(Number(0.0, strict=True), note="largest change per second of each "
                                   "applied command, input units / s"), None),
             "tau": (Vector(Number(0.0), note="first-order lag time constant per input, after the "
                            "dead-zone, s (0: none)"), None)}
#: ``[campaign.actuator]`` keys -> :class:`~nnbs.sim.loop.LoopModel` fields.
ACTUATOR_FIELDS = {"saturation": "saturation", "rate_limit": "rate_limit", "tau": "actuator_tau"}
_CAMPAIGN = {
    "runs": (Number(1.0, integer=True, high=MAX_CAMPAIGN_RUNS, note="number of closed loops"), MISSING),
    "seed": (Number(0.0, integer=True, note="run k draws from (seed, k)"), 0),
    "window_start": (Number(0.0, note="start of the metrics window, s"), 2.0),
    "chunk": (Number(1.0, integer=True, note="runs per engine task"), 250),
    "vary": (lambda v, path: v, {}),
    "sensor": (lambda v, path: check_table(v, path, _SENSOR), {"noise_std": None, "delay_samples": 0}),
    "actuator": (lambda v, path: check_table(v, path, _ACTUATOR), dict.fromkeys(ACTUATOR_FIELDS)),
}
for _check in ("vary", "sensor", "actuator"):
    _CAMPAIGN[_check][0].rule = "must be a table"        # type: ignore[attr-defined]


def _distribution(key: str, value: Any, path: str) -> Distribution:
    """One ``"key" = { kind = [a, b] }`` entry."""
    rule = "must be a table with exactly one of: " + "; ".join(f"{k} = {v}" for k, v in DISTRIBUTIONS.items())
    if not isinstance(value, Mapping) or len(value) != 1:
        raise Invalid(path, value, rule)
    (kind, pair), = value.items()
    if kind not in DISTRIBUTIONS:
        raise Invalid(f"{path}.{kind}", pair, f"unknown distribution {kind!r}; {rule}")
    a, b = _PAIR(pair, f"{path}.{kind}")
    if kind in ("scale", "uniform") and not a <= b:
        raise Invalid(f"{path}.{kind}", list(pair), "must be [low, high] with low <= high")
    if kind == "normal" and not b > 0:
        raise Invalid(f"{path}.{kind}", list(pair), "must be [mean, std] with std > 0")
    return Distribution(kind, a, b)


def parse_campaign(data: Any, source: str = "<dict>") -> CampaignSpec:
    """Validate a ``[campaign]`` table (the dotted keys are checked against the problem by
    :func:`nnbs.campaign.keys.resolve_keys`).

    Parameters
    ----------
    data : object
        The table as read (or :meth:`CampaignSpec.to_dict`).
    source : str
        Names it in error messages (a file's path).

    Returns
    -------
    CampaignSpec
        Raises :class:`CampaignError` naming the field.
    """
    try:
        top = check_table(data, "campaign", _CAMPAIGN)
        vary = top["vary"]
        if not isinstance(vary, Mapping):
            raise Invalid("campaign.vary", vary, 'must be a table of "dotted.key" = { distribution }')
        pairs = tuple((key, _distribution(key, v, f'campaign.vary."{key}"')) for key, v in vary.items())
        sensor, actuator = top["sensor"], top["actuator"]
        loop = LoopModel(noise_std=sensor["noise_std"], delay_samples=sensor["delay_samples"],
                         **{field: actuator[name] for name, field in ACTUATOR_FIELDS.items()})
    except Invalid as exc:
        raise CampaignError(f"{source}: {exc}", exc.path, exc.rule) from None
    return CampaignSpec(runs=top["runs"], seed=top["seed"], vary=pairs, loop=loop,
                        window_start=top["window_start"], chunk=top["chunk"], source=source)


def campaign_names() -> list[str]:
    """Names of the shipped campaign files (``validation/campaign/*.toml``).

    Returns
    -------
    list of str
        Sorted.
    """
    return sorted(p.stem for p in _SHIPPED.glob("*.toml"))


def load_campaign(path: str | os.PathLike) -> CampaignSpec:
    """The ``[campaign]`` table of a TOML file (a campaign file or a scenario file holding one)
    or of a shipped campaign by name.

    Parameters
    ----------
    path : str or os.PathLike
        A file, or a shipped name (``"paper-robustness"``, ``"paper-parameters"``).

    Returns
    -------
    CampaignSpec
        Its ``source`` is the file's path. Raises :class:`CampaignError`.
    """
    if isinstance(path, str) and path in campaign_names():
        path = _SHIPPED / f"{path}.toml"
    path = pathlib.Path(path)
    data = read_toml(path, "campaign", CampaignError)
    if "campaign" not in data:
        raise CampaignError(f"{path}: campaign: missing required key; a [campaign] table "
                            "(runs, seed, vary, sensor, actuator), in the scenario file or a "
                            "campaign file (--campaign FILE)")
    return parse_campaign(data["campaign"], str(path))
