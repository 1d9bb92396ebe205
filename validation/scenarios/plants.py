"""Plant models a scenario file can name: ``[plant] model = "NAME"``.

A :class:`PlantModel` declares, as plain data, the ``[plant]`` keys it takes (with their defaults
and ranges) and its channels (name, order, units), and has a ``build`` function that returns the
:class:`nnbs.symbolic.StrictFeedbackPlant` from CasADi symbols of those keys, the channels' dead-zones
and disturbances. The quadrotor (31)-(34) is built in. Other models come from

* installed packages, through the entry-point group ``nnbs.plants`` (each entry point names a
  ``PlantModel``; a package registers its plants in its ``pyproject.toml``:
  ``[project.entry-points."nnbs.plants"] my_plant = "my_package.plants:MY_PLANT"``), or
* a Python file the user names (``--plugin my_plants.py`` on the command line, ``plugins=`` in
  :func:`nnbs.scenarios.load_problem`): every ``PlantModel`` at its top level.

A scenario file alone never imports or runs code: it can only name a model that one of these
made known, and an unknown name is an error that lists the known ones. Importing this module
imports no CasADi (the schema uses it); ``build`` functions import ``symbolic`` when called.
"""
from __future__ import annotations

import functools
import importlib.util
import os
import pathlib
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Callable, Mapping, Sequence

__all__ = ["ENTRY_POINT_GROUP", "ParameterSpec", "ChannelSpec", "PlantModel", "QUADROTOR",
           "PluginError", "load_plugin", "installed_plants", "known_plants"]

#: Entry-point group through which installed packages register plant models.
ENTRY_POINT_GROUP = "nnbs.plants"


class PluginError(ValueError):
    """A plugin file or entry point that does not give plant models."""


@dataclass(frozen=True)
class ParameterSpec:
    """One ``[plant]`` key: ``default`` (None: required), lower bound ``low`` (None: any finite
    number; ``strict``: the bound itself is excluded), and a ``note`` (meaning and unit) that
    error messages quote. Every key becomes a runtime parameter ``plant.<key>`` of the problem."""

    default: float | None = None
    low: float | None = None
    strict: bool = False
    note: str = ""


@dataclass(frozen=True)
class ChannelSpec:
    """One chain of the plant: ``name`` (the ``[[channel]]`` table that designs its controller),
    ``order`` (number of states), units of its output and of its input."""

    name: str
    order: int
    output_unit: str = ""
    input_unit: str = ""


@dataclass(frozen=True)
class PlantModel:
    """A plant a scenario can name. ``build(params, deadzones, disturbances, p)``: ``params`` maps
    every key of :attr:`parameters` to its CasADi symbol, ``deadzones`` is one
    :class:`nnbs.symbolic.DeadZone` per channel (its slopes and breakpoints symbols too),
    ``disturbances(j, t)`` the disturbance expression of channel j at time ``t`` (to add to the
    last equation of that chain), ``p`` the column of all the problem's parameter symbols, to
    pass to :class:`nnbs.symbolic.StrictFeedbackPlant`. It must return a plant whose chains are
    :attr:`channels`, in order. ``state_names``, ``state_scale``, ``input_scale``: see
    :class:`~nnbs.problem.Problem` (defaults there)."""

    name: str
    parameters: Mapping[str, ParameterSpec]
    channels: tuple[ChannelSpec, ...]
    build: Callable[..., Any]
    description: str = ""
    state_names: tuple[str, ...] | None = None
    state_scale: tuple[float, ...] | None = None
    input_scale: tuple[float, ...] | None = None

    @property
    def nx(self) -> int:
        """Number of states (the sum of the channel orders)."""
        return sum(c.order for c in self.channels)


def _build_quadrotor(params: Mapping[str, Any], deadzones: Sequence[Any],
                     disturbances: Callable[[int, Any], Any], p: Any):
    from nnbs.symbolic import QuadrotorParameters, quadrotor_plant
    return quadrotor_plant(QuadrotorParameters(**params), deadzones, disturbances, p)


def _quadrotor_parameters() -> dict[str, ParameterSpec]:
    positive = lambda note: ParameterSpec(low=0.0, strict=True, note=note)   # noqa: E731
    return {"m": positive("mass, kg"), "g": positive("gravity, m/s^2"),
            **{k: positive("inertia, kg m^2") for k in ("Ix", "Iy", "Iz")},
            "Jr": ParameterSpec(low=0.0, note="rotor inertia, kg m^2"),
            "Omega_r": ParameterSpec(note="rotor speed residual, rad/s"),
            **{k: ParameterSpec(low=0.0, note="drag coefficient") for k in ("Kaz", "Kax3", "Kax5", "Kax7")}}


#: The quadrotor of eqs. (31)-(34): four order-2 chains z, phi, theta, psi (see the README's
#: deviations list for the drag signs and a9).
QUADROTOR = PlantModel(
    name="quadrotor", parameters=_quadrotor_parameters(),
    channels=(ChannelSpec("z", 2, "m", "N"), ChannelSpec("phi", 2, "rad", "N m"),
              ChannelSpec("theta", 2, "rad", "N m"), ChannelSpec("psi", 2, "rad", "N m")),
    build=_build_quadrotor, description="quadrotor, eqs. (31)-(34)",
    # LQR (Bryson) scales: output and rate per chain (m or rad, m/s or rad/s), and per input
    # (N, N m): about the NN's command excursions about hover
    state_scale=(3e-4, 3e-2) * 4, input_scale=(2.0, 0.4, 0.4, 0.4))


def load_plugin(path: str | os.PathLike) -> list[PlantModel]:
    """The plant models at the top level of the Python file ``path`` (it is imported, i.e. run)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise PluginError(f"--plugin {path}: no such file (a Python file defining PlantModel objects)")
    spec = importlib.util.spec_from_file_location(f"nnbs_plugin_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:                      # the user's code: report it, whatever it raised
        raise PluginError(f"--plugin {path}: importing it failed: {type(exc).__name__}: {exc}") from exc
    models = [v for v in vars(module).values() if isinstance(v, PlantModel)]
    if not models:
        raise PluginError(f"--plugin {path}: defines no PlantModel at its top level")
    return models


@functools.lru_cache(maxsize=1)
def installed_plants() -> tuple[PlantModel, ...]:
    """The plant models registered by installed packages (entry-point group ``nnbs.plants``)."""
    models = []
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        model = ep.load()
        if not isinstance(model, PlantModel):
            raise PluginError(f"entry point {ep.name} = {ep.value} (group {ENTRY_POINT_GROUP}): "
                              f"is a {type(model).__name__}, not a PlantModel")
        models.append(model)
    return tuple(models)


def known_plants(plugins: Sequence[PlantModel] = ()) -> dict[str, PlantModel]:
    """Name -> model: the built-in quadrotor, the installed ones and ``plugins`` (later ones
    override earlier ones of the same name)."""
    return {m.name: m for m in (QUADROTOR, *installed_plants(), *plugins)}

