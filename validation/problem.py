"""Turn a validated :class:`~validation.scenarios.schema.Scenario` into the symbolic objects a
simulation needs (plant, controller, reference), collected in a :class:`Problem`.

A user with their own plant builds a :class:`Problem` directly from ``symbolic`` objects.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from symbolic import Controller, StrictFeedbackPlant
from validation.scenarios.schema import ContinuousConfig

__all__ = ["Problem"]


@dataclass(frozen=True, eq=False)
class Problem:
    """A closed-loop problem. ``reference``: CasADi Function ``t (s) -> r (nr,)``; ``x0`` (nx,),
    ``w0`` (nw,) initial state and weights; ``Ts`` sample time and ``T`` horizon (s); any
    ``|x_i| > divergence_bound`` counts as diverged; ``continuous``: integrator settings.
    ``output_units``/``input_units``: one label per chain, for tables and figures."""

    name: str
    plant: StrictFeedbackPlant
    controller: Controller
    reference: ca.Function
    x0: np.ndarray
    w0: np.ndarray
    Ts: float
    T: float
    divergence_bound: float
    continuous: ContinuousConfig
    output_units: tuple[str, ...]
    input_units: tuple[str, ...]

    @property
    def channel_names(self) -> list[str]:
        return [c.name for c in self.controller.chains]

    @property
    def samples(self) -> int:
        """Number of controller samples ``N = round(T / Ts)``."""
        return int(round(self.T / self.Ts))
