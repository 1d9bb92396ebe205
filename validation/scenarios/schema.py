"""Scenario files: every number of a run, validated into frozen dataclasses (README, Deviations).

A scenario is a TOML file (see ``validation/scenarios/paper.toml``, the annotated template) or the
equivalent dict. :func:`parse_scenario` checks everything before anything is returned: unknown keys
at every level, types, finiteness, ranges, lengths and the cross-field rules; a problem raises
:class:`ScenarioError` with ``<source>: <field path> = <value!r>: <rule>``.

The ``[plant]`` table names a plant model (:mod:`nnbs.scenarios.plants`: the built-in
quadrotor, installed ones, plugins) whose declaration gives the keys of that table, the channels
(names, orders) the ``[[channel]]`` tables must follow and the length of ``x0``.

Pure data: stdlib + numpy only (no CasADi, no ``symbolic``), so the numpy reference can use it.
Units are SI (the quadrotor's: m, rad, s, kg, N, N m).
"""
from __future__ import annotations

import math
import numbers
import os
import pathlib
import re
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Callable, Mapping

import numpy as np

from nnbs.limits import MAX_INPUT_DIM, MAX_NAME_LENGTH, MAX_NODES, MAX_STEPS_PER_OUTPUT
from nnbs.options import METHODS, ContinuousOptions

from .plants import PlantModel, known_plants

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

__all__ = [
    "ScenarioError", "Sinusoid", "DeadZoneConfig", "PlantConfig", "NetworkConfig",
    "FiniteTimeConfig", "ChannelConfig", "SimulationConfig", "Scenario",
    "load_scenario", "read_toml", "scenario_names", "scenario_path", "parse_scenario",
    "CENTRES", "NN_INPUTS",
]

CENTRES = ("diagonal", "grid", "explicit")      #: RBF centre generators (README, Deviations)
NN_INPUTS = ("chain_states", "leading_states", "errors")   #: NN input choices (README, Deviations)
_DIR = pathlib.Path(__file__).parent


class ScenarioError(ValueError):
    """Invalid scenario: ``<source>: <field path> = <value!r>: <rule / allowed range>``."""


# ------------------------------------------------------------------------------------------------
# The dataclasses
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sinusoid:
    """``value(t) = offset + sin * sin(omega t) + cos * cos(omega t)``; ``omega`` in rad/s, t in s."""

    offset: float = 0.0
    sin: float = 0.0
    cos: float = 0.0
    omega: float = 0.0

    def __call__(self, t: Any) -> Any:
        """Evaluate at ``t`` (float -> float, ndarray -> ndarray of the same shape)."""
        t = np.asarray(t, dtype=float)
        v = self.offset + self.sin * np.sin(self.omega * t) + self.cos * np.cos(self.omega * t)
        return float(v) if v.ndim == 0 else v


@dataclass(frozen=True)
class DeadZoneConfig:
    """Dead-zone (README, Deviations): slopes ``s_r``, ``s_l`` (output per input unit) and breakpoints
    ``h_r``, ``h_l`` (input units: N or N m), all magnitudes > 0."""

    s_r: float
    s_l: float
    h_r: float
    h_l: float


@dataclass(frozen=True)
class PlantConfig:
    """The ``[plant]`` table: ``model`` (a plant model's name) and ``values``, one number per key
    the model declares (e.g. the quadrotor's ``m``, ``Ix``, ...), also readable as attributes."""

    model: str
    values: Mapping[str, float]

    def __getattr__(self, key: str) -> float:
        values = self.__dict__.get("values", {})
        if key in values:
            return values[key]
        raise AttributeError(f"PlantConfig has no key {key!r} (model {self.__dict__.get('model')!r})")


@dataclass(frozen=True)
class NetworkConfig:
    """RBF network of every step (README, Deviations). ``nodes``: diagonal -> number of nodes, grid -> nodes
    per axis, explicit -> ``len(points)``. ``range``: ``(low, high)`` of the generated centres
    (None for explicit). ``width``: Gaussian width(s) b, one value or one per node."""

    centres: str
    nodes: int
    range: tuple[float, float] | None
    points: tuple[tuple[float, ...], ...] | None
    width: tuple[float, ...]
    bias: bool
    inputs: str
    include_reference: bool = False

    def input_dims(self, order: int) -> tuple[int, ...]:
        """Dimension of the NN input ``X_i`` of each step of a chain of ``order`` (README, Deviations)."""
        return _input_dims(self.inputs, self.include_reference, order)

    def centre_count(self, dim: int) -> int:
        """Number of Gaussian nodes of a step whose input has dimension ``dim``."""
        return self.nodes ** dim if self.centres == "grid" else self.nodes


@dataclass(frozen=True)
class FiniteTimeConfig:
    """Finite-time option of a channel: ``-k_i sig(z_i)^gamma`` in the bracket of (11) and (17),
    ``sig(z)^gamma = |z|^gamma sign(z)``; ``gamma`` in (0, 1), ``k`` one per step, >= 0."""

    gamma: float
    k: tuple[float, ...]


@dataclass(frozen=True)
class ChannelConfig:
    """One chain (README, Deviations): reference ``r(t)`` of its output, disturbance ``delta(t)`` on its last
    equation, dead-zone, and per-step gains ``K`` (> 0), floors ``g_min`` (>= 0), rates ``beta``,
    ``xi``, ``eta`` (>= 0), initial bias weights ``w0_bias`` (W, G^) and ``v0_bias`` (V, F^);
    ``finite_time``: None (the paper's laws) or the :class:`FiniteTimeConfig` option."""

    name: str
    reference: Sinusoid
    disturbance: Sinusoid
    deadzone: DeadZoneConfig
    K: tuple[float, ...]
    g_min: tuple[float, ...]
    beta: tuple[float, ...]
    xi: tuple[float, ...]
    eta: tuple[float, ...]
    w0_bias: tuple[float, ...] = ()
    v0_bias: tuple[float, ...] = ()
    finite_time: FiniteTimeConfig | None = None

    @property
    def order(self) -> int:
        """Chain order ``n`` (number of steps)."""
        return len(self.K)


@dataclass(frozen=True)
class SimulationConfig:
    """Sample time ``Ts`` (s), horizon ``T`` (s), initial state ``x0`` (nx,), divergence bound on
    every ``|x_i|``, and the continuous-time integrator settings."""

    Ts: float
    T: float
    x0: tuple[float, ...] = ()
    divergence_bound: float = 1e3
    continuous: ContinuousOptions = field(default_factory=ContinuousOptions)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: plant, network, one channel per chain of the plant (in its order),
    controller switches (``projection``, ``coupling``, README, Deviations) and simulation settings."""

    name: str
    description: str
    plant: PlantConfig
    network: NetworkConfig
    channels: tuple[ChannelConfig, ...]
    projection: bool
    coupling: bool
    simulation: SimulationConfig

    def replace(self, changes: Mapping[str, Any], plants: Mapping[str, PlantModel] | None = None) -> Scenario:
        """A validated copy with the fields named by dotted keys changed, e.g.
        ``{"simulation.Ts": 1e-4, "plant.m": 0.5, "channel.z.deadzone.s_r": 1.2}`` (a channel by
        name; lists whole). Raises :class:`ScenarioError` naming the key."""
        def change(data: dict) -> None:
            for key, value in changes.items():
                table, leaf = _dotted_parent(data, key)
                table[leaf] = value
        label = ", ".join(f"{k} = {v!r}" for k, v in changes.items())
        return self.edit(change, f"{self.name} with {label}", plants)

    def edit(self, change: Callable[[dict], None], source: str,
             plants: Mapping[str, PlantModel] | None = None) -> Scenario:
        """A validated copy after ``change(data)`` edited the scenario's plain data (the TOML
        layout of :meth:`to_dict`, a fresh copy) in place: exactly what editing the file gives.
        ``source`` names the copy in error messages. Every derived scenario is made here."""
        data = self.to_dict()
        change(data)
        return parse_scenario(data, source, plants)

    def to_dict(self) -> dict:
        """Plain data in the TOML layout (lists, no tuples); ``parse_scenario`` round-trips it."""
        network = {k: v for k, v in _plain(self.network).items() if v is not None}
        return {
            "name": self.name,
            "description": self.description,
            "plant": {"model": self.plant.model, **self.plant.values},
            "network": network,
            "controller": {"projection": self.projection, "coupling": self.coupling},
            "simulation": _plain(self.simulation),
            "channel": [{k: v for k, v in _plain(c).items() if v is not None} for c in self.channels],
        }


def _dotted_parent(data: dict, key: str) -> tuple[dict, str]:
    """The table of ``data`` (the TOML layout) holding dotted ``key`` and the key's last part;
    ``channel.<name>.`` selects the ``[[channel]]`` table of that name."""
    parts = key.split(".")
    table, rest = data, parts
    if parts[0] == "channel":
        named = [c for c in data["channel"] if len(parts) > 2 and c.get("name") == parts[1]]
        if not named:
            names = ", ".join(str(c.get("name")) for c in data["channel"])
            raise ScenarioError(f"{key}: names no field: channel keys are channel.<name>.<key> "
                                f"with a channel name of {names}")
        table, rest = named[0], parts[2:]
    for part in rest[:-1]:
        if not isinstance(table.get(part), dict):
            raise ScenarioError(f"{key}: names no field of the scenario ({part!r} is not a table)")
        table = table[part]
    if rest[-1] not in table or isinstance(table[rest[-1]], dict):
        raise ScenarioError(f"{key}: names no field of the scenario (fields there: "
                            f"{', '.join(k for k in table if not isinstance(table[k], dict))})")
    return table, rest[-1]


def _input_dims(inputs: str, include_reference: bool, order: int) -> tuple[int, ...]:
    """README, Deviations: chain_states -> n; leading_states, errors -> i (1-based step); +1 with r."""
    return tuple((order if inputs == "chain_states" else i + 1) + int(include_reference)
                 for i in range(order))


def _plain(obj: Any) -> Any:
    """Dataclasses -> dicts, tuples -> lists, recursively."""
    if is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [_plain(v) for v in obj]
    return obj


# ------------------------------------------------------------------------------------------------
# Value checkers: each is ``check(value, path) -> converted value`` with a ``rule`` text
# ------------------------------------------------------------------------------------------------
class _Invalid(Exception):
    """A rule broken at ``path``; ``parse_scenario`` prefixes the source."""

    def __init__(self, path: str, value: Any, rule: str) -> None:
        text = (f"{path}: missing required key; {rule}" if value is _MISSING
                else f"{path} = {value!r}: {rule}")
        super().__init__(text)


_MISSING: Any = type("_Missing", (), {"__repr__": lambda self: "<missing>"})()


def _is_real(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


@dataclass(frozen=True)
class _Num:
    """A finite number (or integer) with an optional lower bound, strict or not."""

    low: float | None = None
    strict: bool = False
    integer: bool = False
    note: str = ""
    high: float | None = None

    @property
    def what(self) -> str:
        kind = "an integer" if self.integer else "a finite number"
        return (kind + ("" if self.low is None else f" {'>' if self.strict else '>='} {self.low:g}")
                + ("" if self.high is None else f"{' and' if self.low is not None else ''} <= {self.high:g}"))

    @property
    def rule(self) -> str:
        return f"must be {self.what}" + (f" ({self.note})" if self.note else "")

    def __call__(self, v: Any, path: str) -> float | int:
        typed = _is_real(v) and (not self.integer or isinstance(v, numbers.Integral))
        if typed and math.isfinite(v) and (self.low is None or v > self.low
                                           or (not self.strict and v == self.low)) \
                and (self.high is None or v <= self.high):
            return int(v) if self.integer else float(v)
        raise _Invalid(path, v, self.rule)


@dataclass(frozen=True)
class _Vec:
    """A list of ``item`` values, of ``length`` entries when given (``scalar``: a bare value is
    accepted as a one-entry list)."""

    item: _Num
    length: int | None = None
    note: str = ""
    scalar: bool = False

    @property
    def rule(self) -> str:
        size = f"{self.length} entries" if self.length else "one or more entries"
        return (f"must be a {'number or a ' if self.scalar else ''}list of {size}, each "
                f"{self.item.what}" + (f" ({self.note})" if self.note else ""))

    def __call__(self, v: Any, path: str) -> tuple:
        if self.scalar and _is_real(v):
            return (self.item(v, path),)
        if not isinstance(v, (list, tuple)) or len(v) == 0 or (self.length and len(v) != self.length):
            raise _Invalid(path, v, self.rule)
        return tuple(self.item(x, f"{path}[{k}]") for k, x in enumerate(v))


@dataclass(frozen=True)
class _Choice:
    """One of a fixed set of values (strings, or bools)."""

    options: tuple
    rule_text: str = ""

    @property
    def rule(self) -> str:
        return self.rule_text or "must be one of " + ", ".join(repr(o) for o in self.options)

    def __call__(self, v: Any, path: str) -> Any:
        if any(type(v) is type(o) and v == o for o in self.options):
            return v
        raise _Invalid(path, v, self.rule)


@dataclass(frozen=True)
class _Str:
    """A string, optionally matching ``pattern``."""

    pattern: str = ""
    rule: str = "must be a string"

    def __call__(self, v: Any, path: str) -> str:
        if isinstance(v, str) and re.fullmatch(self.pattern or ".*", v, re.S):
            return v
        raise _Invalid(path, v, self.rule)


@dataclass(frozen=True)
class _Raw:
    """Passed through unchecked here (checked by its own function below)."""

    rule: str

    def __call__(self, v: Any, path: str) -> Any:
        return v


_BOOL = _Choice((True, False), "must be true or false (a TOML boolean)")
_ANY_NUM = _Num()
_POS = _Num(0.0, strict=True)
_NONNEG = _Num(0.0)
_Spec = Mapping[str, tuple[Callable[[Any, str], Any], Any]]   # key -> (check, default or _MISSING)


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _table(data: Any, path: str, spec: _Spec) -> dict[str, Any]:
    """Check that ``data`` is a table with only the keys of ``spec``; check or default each key."""
    if not isinstance(data, Mapping):
        raise _Invalid(path or "(top level)", data, f"must be a table with keys {', '.join(spec)}")
    for key in data:
        if key not in spec:
            raise _Invalid(_join(path, key), data[key], f"unknown key (allowed: {', '.join(spec)})")
    out = {}
    for key, (check, default) in spec.items():
        if key in data:
            out[key] = check(data[key], _join(path, key))
        elif default is _MISSING:
            raise _Invalid(_join(path, key), _MISSING, check.rule)  # type: ignore[attr-defined]
        else:
            out[key] = default
    return out


def _sub(spec: _Spec, build: Callable[..., Any]) -> Callable[[Any, str], Any]:
    """Checker of a sub-table: ``build(**checked keys)``."""
    def check(v: Any, path: str) -> Any:
        return build(**_table(v, path, spec))
    check.rule = f"a table with keys {', '.join(spec)}"  # type: ignore[attr-defined]
    return check


# ------------------------------------------------------------------------------------------------
# The tables
# ------------------------------------------------------------------------------------------------
_REQ = _MISSING
_NETWORK: _Spec = {
    "centres": (_Choice(CENTRES), _REQ),
    "nodes": (_Num(1.0, integer=True, high=MAX_NODES, note="diagonal: nodes; grid: nodes per axis"), None),
    "range": (_Vec(_ANY_NUM, 2, "[low, high] with low < high"), None),
    "points": (_Raw("a list of centres"), None),
    "width": (_Vec(_Num(0.0, True), note="Gaussian width b: one value, or one per node",
                   scalar=True), _REQ),
    "bias": (_BOOL, _REQ),
    "inputs": (_Choice(NN_INPUTS), _REQ),
    "include_reference": (_BOOL, False),
}
_CONTROLLER: _Spec = {"projection": (_BOOL, False), "coupling": (_BOOL, False)}
_CONTINUOUS: _Spec = {
    "method": (_Choice(METHODS), ContinuousOptions.method),
    "rtol": (_POS, ContinuousOptions.rtol),
    "atol": (_POS, ContinuousOptions.atol),
    "max_steps": (_Num(1.0, integer=True, high=MAX_STEPS_PER_OUTPUT, note="integrator steps per output interval"),
                  ContinuousOptions.max_steps),
    "output_dt": (_Num(0.0, True, note="s, and <= T"), ContinuousOptions.output_dt),
}
_SIMULATION: _Spec = {
    "Ts": (_Num(0.0, True, note="sample time, s, and < T"), _REQ),
    "T": (_Num(0.0, True, note="horizon, s"), _REQ),
    "divergence_bound": (_POS, SimulationConfig.divergence_bound),
    "continuous": (_sub(_CONTINUOUS, ContinuousOptions), ContinuousOptions()),
}
_SINUSOID: _Spec = {k: (_ANY_NUM, 0.0) for k in ("offset", "sin", "cos", "omega")}
_DZ_RULE = "dead-zone slopes and breakpoints are magnitudes, README, Deviations"
_DEADZONE: _Spec = {k: (_Num(0.0, True, note=_DZ_RULE), _REQ) for k in ("s_r", "s_l", "h_r", "h_l")}


def _channel_spec(order: int, model: str) -> _Spec:
    """Keys of a ``[[channel]]`` table of a chain of ``order`` steps."""
    steps = lambda item: _Vec(item, order, f"one per step; this {model} chain has order {order}")  # noqa: E731
    return {
        "name": (_Raw("the channel name"), _REQ),
        "reference": (_sub(_SINUSOID, Sinusoid), _REQ),
        "disturbance": (_sub(_SINUSOID, Sinusoid), _REQ),
        "deadzone": (_sub(_DEADZONE, DeadZoneConfig), _REQ),
        "K": (steps(_POS), _REQ),
        "g_min": (steps(_NONNEG), _REQ),
        **{k: (steps(_NONNEG), _REQ) for k in ("beta", "xi", "eta")},
        **{k: (steps(_ANY_NUM), (0.0,) * order) for k in ("w0_bias", "v0_bias")},
        "finite_time": (_finite_time(steps(_NONNEG)), None),
    }


def _finite_time(k_rule: _Vec) -> Callable[[Any, str], FiniteTimeConfig]:
    """Checker of ``finite_time = { gamma, k }``: 0 < gamma < 1, ``k`` by ``k_rule`` (one per step, >= 0)."""
    spec: _Spec = {"gamma": (_Num(0.0, True, note="exponent of sig(z)^gamma, and < 1"), _REQ),
                   "k": (k_rule, _REQ)}

    def check(v: Any, path: str) -> FiniteTimeConfig:
        ft = FiniteTimeConfig(**_table(v, path, spec))
        if not ft.gamma < 1.0:
            raise _Invalid(f"{path}.gamma", ft.gamma, "must be a finite number > 0 and < 1 (exponent "
                           "of sig(z)^gamma: gamma >= 1 is not a finite-time term)")
        return ft
    check.rule = "a table { gamma = 0 < g < 1, k = [one per step, >= 0] }"  # type: ignore[attr-defined]
    return check


_TOP: _Spec = {
    "name": (_Str(rf"[A-Za-z0-9][A-Za-z0-9_.-]{{0,{MAX_NAME_LENGTH - 1}}}", "must be a non-empty "
                  f"string of at most {MAX_NAME_LENGTH} letters, digits, '_', '.', '-' (it names "
                  "output files)"), _REQ),
    "description": (_Str(), ""),
    "plant": (_Raw("the [plant] table: model = NAME and that model's keys"), _REQ),
    "network": (_Raw("the [network] table"), _REQ),
    "controller": (_Raw("the [controller] table"), {}),
    "simulation": (_Raw("the [simulation] table"), _REQ),
    "channel": (_Raw("one [[channel]] table per chain of the plant"), _REQ),
    # a robustness campaign on this scenario: checked by nnbs.campaign (README "Robustness")
    "campaign": (_Raw("the [campaign] table"), None),
}


def _plant(data: Any, plants: Mapping[str, PlantModel]) -> tuple[PlantConfig, PlantModel]:
    """``[plant]``: ``model`` names a known plant model, whose declared keys the rest must be."""
    known = ", ".join(repr(k) for k in plants)
    if not isinstance(data, Mapping):
        raise _Invalid("plant", data, f"must be a table with model = one of {known}")
    model_name = data.get("model", _MISSING)
    if model_name not in plants:
        raise _Invalid("plant.model", model_name, f"must name a known plant model: {known} (others "
                       "come from installed packages or --plugin FILE.py; a scenario file cannot load code)")
    model = plants[model_name]
    spec: _Spec = {"model": (_Raw("the plant model"), _REQ)}
    for key, p in model.parameters.items():
        spec[key] = (_Num(p.low, p.strict, note=p.note), _REQ if p.default is None else float(p.default))
    values = _table(data, "plant", spec)
    values.pop("model")
    return PlantConfig(model_name, values), model


def _network(data: Any, orders: set[int]) -> NetworkConfig:
    """``[network]``: generator-specific keys and the width / points sizes of every step of
    chains of the given ``orders``."""
    n = _table(data, "network", _NETWORK)
    kind, points = n["centres"], n["points"]
    dims = tuple(sorted({d for order in orders for d in _input_dims(n["inputs"], n["include_reference"], order)}))
    if kind == "explicit":
        if n["range"] is not None:
            raise _Invalid("network.range", list(n["range"]), "has no effect with centres = 'explicit'")
        if points is None:
            raise _Invalid("network.points", _MISSING, "required with centres = 'explicit': a list "
                           "of centres, each a list of NN-input coordinates")
        if not isinstance(points, (list, tuple)) or not points:
            raise _Invalid("network.points", points, "must be a non-empty list of centres (rows)")
        if len(set(dims)) > 1:
            raise _Invalid("network.points", points, f"explicit centres need one NN input dimension "
                           f"for every step, but inputs = {n['inputs']!r} gives dimensions "
                           f"{dims} (use 'chain_states', or a generated set of centres)")
        row = _Vec(_ANY_NUM, dims[0], f"a centre: one coordinate per NN input, inputs = "
                   f"{n['inputs']!r}, include_reference = {n['include_reference']}")
        points = tuple(row(p, f"network.points[{k}]") for k, p in enumerate(points))
        if n["nodes"] is not None and n["nodes"] != len(points):
            raise _Invalid("network.nodes", n["nodes"], f"must equal the number of explicit "
                           f"points, {len(points)} (or be left out)")
        n["nodes"], n["points"] = len(points), points
    else:
        if points is not None:
            raise _Invalid("network.points", points, "only used with centres = 'explicit'")
        for key in ("nodes", "range"):
            if n[key] is None:
                raise _Invalid(f"network.{key}", _MISSING, f"required with centres = {kind!r}: "
                               + _NETWORK[key][0].rule)  # type: ignore[attr-defined]
        if not n["range"][0] < n["range"][1]:
            raise _Invalid("network.range", list(n["range"]), "must be [low, high] with low < high")
    net = NetworkConfig(**n)
    if max(dims) > MAX_INPUT_DIM:
        raise _Invalid("network.inputs", n["inputs"], f"gives an NN input of dimension {max(dims)}, "
                       f"more than the limit of {MAX_INPUT_DIM}")
    counts = sorted({net.centre_count(d) for d in dims})
    if counts[-1] > MAX_NODES:
        raise _Invalid("network.nodes", n["nodes"], f"gives {counts[-1]} Gaussian nodes in one step "
                       f"({n['nodes']}^{max(dims)} on a grid), more than the limit of {MAX_NODES}")
    if len(net.width) != 1 and [len(net.width)] != counts:
        rule = (f"must be one value or a list of {counts[0]} (one per node)" if len(counts) == 1
                else f"must be a single value: the steps have {' and '.join(map(str, counts))} nodes")
        raise _Invalid("network.width", list(net.width), rule)
    return net


def _channels(data: Any, bias: bool, model: PlantModel) -> tuple[ChannelConfig, ...]:
    """The ``[[channel]]`` tables: one per chain of ``model``, named and ordered as its channels."""
    names = [c.name for c in model.channels]
    rule = (f"must be exactly {len(names)} [[channel]] tables named {', '.join(names)} (the "
            f"chains of plant model {model.name!r})")
    if not isinstance(data, (list, tuple)) or len(data) != len(names):
        got = [c.get("name") if isinstance(c, Mapping) else c for c in data] \
            if isinstance(data, (list, tuple)) else data
        raise _Invalid("channel", got, rule + " in that order")
    out = []
    for j, (raw, want) in enumerate(zip(data, model.channels)):
        name = raw.get("name", _MISSING) if isinstance(raw, Mapping) else None
        if isinstance(raw, Mapping) and name != want.name:
            raise _Invalid(f"channel[{j}].name", name, f"must be {want.name!r} (channels are "
                           f"{', '.join(names)}, in that order)")
        path = f"channel[{j}] ({want.name})" if name is not None else f"channel[{j}]"
        c = ChannelConfig(**_table(raw, path, _channel_spec(want.order, model.name)))
        for key in ("w0_bias", "v0_bias"):
            if not bias and any(getattr(c, key)):
                raise _Invalid(f"{path}.{key}", list(getattr(c, key)), "must be all zero when "
                               "network.bias = false (there is no bias weight to initialise)")
        for i, (g_min, w0) in enumerate(zip(c.g_min, c.w0_bias)):
            if g_min == 0.0 and w0 <= 0.0:
                raise _Invalid(f"{path}.g_min[{i}]", g_min, f"must be > 0 when the initial G^ "
                               f"weights of step {i + 1} are zero (w0_bias[{i}] = {w0:g}): "
                               "G^(0) = max(W^T Theta, g_min) = 0 and eqs. (11)/(17) divide by "
                               "zero at start-up; raise g_min or (with network.bias) w0_bias")
        out.append(c)
    return tuple(out)


def _simulation(data: Any, model: PlantModel) -> SimulationConfig:
    """``[simulation]``: 0 < Ts < T, output_dt <= T, ``x0`` one value per state of ``model``."""
    names = model.state_names or tuple(f"x{i + 1}" for i in range(model.nx))
    spec = {**_SIMULATION, "x0": (_Vec(_ANY_NUM, model.nx, f"initial state [{', '.join(names)}]"),
                                  (0.0,) * model.nx)}
    sim = SimulationConfig(**_table(data, "simulation", spec))
    if not sim.Ts < sim.T:
        raise _Invalid("simulation.Ts", sim.Ts, f"must be < T = {sim.T:g} s (sample time, s, > 0)")
    if sim.continuous.output_dt > sim.T:
        raise _Invalid("simulation.continuous.output_dt", sim.continuous.output_dt,
                       f"must be > 0 and <= T = {sim.T:g} s")
    return sim


# ------------------------------------------------------------------------------------------------
# Public functions
# ------------------------------------------------------------------------------------------------
def parse_scenario(data: dict, source: str = "<dict>", plants: Mapping[str, PlantModel] | None = None) -> Scenario:
    """Validate a scenario dict (the TOML layout) into a :class:`Scenario`; ``source`` names it in
    error messages; ``plants``: the plant models it may name (default
    :func:`~nnbs.scenarios.plants.known_plants`: built-in and installed). Raises
    :class:`ScenarioError`."""
    try:
        top = _table(data, "", _TOP)
        plant, model = _plant(top["plant"], known_plants() if plants is None else plants)
        network = _network(top["network"], {c.order for c in model.channels})
        controller = _table(top["controller"], "controller", _CONTROLLER)
        simulation = _simulation(top["simulation"], model)
        channels = _channels(top["channel"], network.bias, model)
    except _Invalid as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return Scenario(name=top["name"], description=top["description"], plant=plant,
                    network=network, channels=channels, simulation=simulation, **controller)


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (``validation/scenarios/*.toml``)."""
    return sorted(p.stem for p in _DIR.glob("*.toml"))


def scenario_path(name: str) -> pathlib.Path:
    """File of the shipped scenario ``name`` (copy it to make your own)."""
    if name not in scenario_names():
        raise ScenarioError(f"unknown scenario {name!r}: known scenarios are "
                            f"{', '.join(scenario_names())} (or give a path to a .toml file)")
    return _DIR / f"{name}.toml"


def load_scenario(name_or_path: str | os.PathLike, plants: Mapping[str, PlantModel] | None = None) -> Scenario:
    """Load a shipped scenario by name (``"paper"``, ``"paper-literal"``) or a ``.toml`` file
    (``plants``: see :func:`parse_scenario`)."""
    text = os.fspath(name_or_path)
    if isinstance(name_or_path, str) and text in scenario_names():
        path = scenario_path(text)
    elif isinstance(name_or_path, os.PathLike) or text.endswith(".toml") or os.sep in text or "/" in text:
        path = pathlib.Path(text)
    else:
        path = scenario_path(text)  # raises: unknown name, lists the known ones
    return parse_scenario(read_toml(path), str(path), plants)


def read_toml(path: str | os.PathLike, what: str = "scenario", error: type[Exception] = ScenarioError) -> dict:
    """The TOML file ``path`` as a dict; an unreadable file or a syntax error raises ``error``
    with ``<path>: cannot read <what> file: ...`` or ``<path>: TOML syntax error: ...``."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as exc:
        raise error(f"{path}: cannot read {what} file: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{path}: TOML syntax error: {exc}") from None
