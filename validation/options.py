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
    """CVODES settings: ``method`` (one of :data:`METHODS`), relative and absolute tolerances,
    ``max_steps`` per output interval (bounds the work of one interval), output grid spacing
    ``output_dt`` (s)."""

    method: str = "bdf"
    rtol: float = 1e-6
    atol: float = 1e-8
    max_steps: int = 2000
    output_dt: float = 1e-3
