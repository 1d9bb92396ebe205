"""Integrator options of the continuous-time run (pure data: no CasADi, so the scenario schema
can use them too)."""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["METHODS", "ContinuousOptions"]

#: CVODES linear multistep methods: "bdf" for stiff loops, "adams" for loops whose right-hand
#: side is discontinuous (projection, floors), where BDF can stall.
METHODS = ("bdf", "adams")


@dataclass(frozen=True)
class ContinuousOptions:
    """CVODES settings of the continuous-time run.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    rtol, atol : float
        Relative and absolute tolerances.
    max_steps : int
        Most integrator steps per output interval (bounds the work of one interval).
    output_dt : float
        Output grid spacing, s.
    """

    method: str = "bdf"
    rtol: float = 1e-6
    atol: float = 1e-8
    max_steps: int = 2000
    output_dt: float = 1e-3
