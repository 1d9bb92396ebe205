"""Strict-feedback plant of one or more chains, eq. (1) (SPEC 1).

Chain j: ``x_{j,i}' = f_{j,i}(x) + g_{j,i}(x) x_{j,i+1} + delta_{j,i}(t)`` for ``i < n`` and
``x_{j,n}' = f_{j,n}(x) + g_{j,n}(x) Uz_j(u_j) + delta_{j,n}(t)``, output ``y_j = x_{j,1}``.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .deadzone import DeadZone, deadzone

__all__ = ["Chain", "StrictFeedbackPlant"]


@dataclass(frozen=True, eq=False)
class Chain:
    """One chain: ``states`` (indices into x of ``x_{j,1}..x_{j,n}``); ``f``, ``g``: CasADi
    expressions of the plant's ``x`` (one per equation); ``delta``: expressions of the plant's
    ``t`` (one per equation, 0 for none); ``deadzone`` on the chain's input ``u_j``."""

    states: tuple[int, ...]
    f: tuple
    g: tuple
    delta: tuple
    deadzone: DeadZone
    name: str = "chain"

    def __post_init__(self) -> None:
        n = len(self.states)
        for field in ("f", "g", "delta"):
            if len(getattr(self, field)) != n:
                raise ValueError(f"Chain[{self.name}].{field}: needs {n} expressions (one per state)")

    @property
    def order(self) -> int:
        return len(self.states)


class StrictFeedbackPlant:
    """Plant (1) over the symbols ``x`` (SX, nx) and ``t`` (SX scalar) used in the chains'
    expressions. Every state belongs to exactly one chain.

    Functions: ``dynamics(x, u, t) -> xdot`` (dead-zones applied to ``u``) and
    ``dynamics_uz(x, uz, t) -> xdot`` (``uz``: dead-zone outputs). ``deadzones(u) -> uz``.
    """

    def __init__(self, x: ca.SX, t: ca.SX, chains) -> None:
        self.x, self.t = x, t
        self.chains: tuple[Chain, ...] = tuple(chains)
        self.nx = x.numel()
        self.nu = len(self.chains)
        used = sorted(s for c in self.chains for s in c.states)
        if used != list(range(self.nx)):
            raise ValueError(f"StrictFeedbackPlant.chains: state indices {used} must cover 0..{self.nx - 1} once each")
        uz = ca.SX.sym("uz", self.nu)
        u = ca.SX.sym("u", self.nu)
        xdot = [None] * self.nx
        for j, chain in enumerate(self.chains):
            for i, s in enumerate(chain.states):
                drive = x[chain.states[i + 1]] if i < chain.order - 1 else uz[j]
                xdot[s] = chain.f[i] + chain.g[i] * drive + chain.delta[i]
        xdot = ca.vertcat(*xdot)
        self.dynamics_uz = ca.Function("dynamics_uz", [x, uz, t], [xdot], ["x", "uz", "t"], ["xdot"])
        uz_of_u = ca.vertcat(*[deadzone(u[j], c.deadzone) for j, c in enumerate(self.chains)])
        self.deadzones = ca.Function("deadzones", [u], [uz_of_u], ["u"], ["uz"])
        self.dynamics = ca.Function("dynamics", [x, u, t], [self.dynamics_uz(x, uz_of_u, t)],
                                    ["x", "u", "t"], ["xdot"])

    @property
    def output_states(self) -> list[int]:
        """Index of each chain's output ``y_j = x_{j,1}``."""
        return [c.states[0] for c in self.chains]
