"""Strict-feedback plant of one or more chains, eq. (1).

Chain j: ``x_{j,i}' = f_{j,i}(x) + g_{j,i}(x) x_{j,i+1} + delta_{j,i}(t)`` for ``i < n`` and
``x_{j,n}' = f_{j,n}(x) + g_{j,n}(x) Uz_j(u_j) + delta_{j,n}(t)``, output ``y_j = x_{j,1}``.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .deadzone import DeadZone, deadzone

__all__ = ["Chain", "StrictFeedbackPlant"]


@dataclass(frozen=True, eq=False)
class Chain:
    """One chain of plant (1). Any expression may use the plant's runtime parameters ``p`` (see
    :class:`StrictFeedbackPlant`).

    Parameters
    ----------
    states : tuple of int
        Indices into x of ``x_{j,1}..x_{j,n}``.
    f, g : tuple
        CasADi expressions (or numbers) of the plant's ``x``, one per equation.
    delta : tuple
        Disturbances: expressions of the plant's ``t``, one per equation (0 for none).
    deadzone : DeadZone
        On the chain's input ``u_j``.
    name : str
    """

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
        """Chain order ``n``."""
        return len(self.states)


class StrictFeedbackPlant:
    """Plant (1). Every state belongs to exactly one chain.

    Parameters
    ----------
    x : SX (nx,)
        The state symbols.
    t : SX
        The time symbol (s).
    chains : sequence of Chain
    p : SX, optional
        The runtime parameters: a column of named scalar symbols (e.g.
        ``ca.vertcat(ca.SX.sym("m"), ...)``) used in the chains' expressions and dead-zones;
        default none.

    Attributes
    ----------
    dynamics, dynamics_uz, deadzones : casadi.Function
        ``dynamics(x, u, t, p) -> xdot`` (dead-zones applied to ``u``), ``dynamics_uz(x, uz, t,
        p) -> xdot`` (``uz``: dead-zone outputs) and ``deadzones(u, p) -> uz``; ``p``: the
        parameter values, ``np`` entries in the order of :attr:`parameter_names`.
    """

    def __init__(self, x: ca.SX, t: ca.SX, chains, p: ca.SX | None = None) -> None:
        self.x, self.t = x, t
        self.p = ca.SX(0, 1) if p is None else ca.vec(ca.SX(p))
        self.chains: tuple[Chain, ...] = tuple(chains)
        self.nx = x.numel()
        self.nu = len(self.chains)
        if not all(self.p[k].is_symbolic() for k in range(self.p.numel())):
            raise ValueError("StrictFeedbackPlant.p: must be a column of scalar symbols (ca.SX.sym)")
        # read once: each name is a CasADi call (a problem's parameter vector is read by name)
        self._parameter_names = names = tuple(self.p[k].name() for k in range(self.p.numel()))
        if len(set(names)) != len(names):
            raise ValueError(f"StrictFeedbackPlant.p: parameter names {names} must be distinct")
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
        P = self.p
        self.dynamics_uz = ca.Function("dynamics_uz", [x, uz, t, P], [xdot], ["x", "uz", "t", "p"], ["xdot"])
        uz_of_u = ca.vertcat(*[deadzone(u[j], c.deadzone) for j, c in enumerate(self.chains)])
        self.deadzones = ca.Function("deadzones", [u, P], [uz_of_u], ["u", "p"], ["uz"])
        self.dynamics = ca.Function("dynamics", [x, u, t, P], [self.dynamics_uz(x, uz_of_u, t, P)],
                                    ["x", "u", "t", "p"], ["xdot"])

    def bind(self, values) -> "StrictFeedbackPlant":
        """The same plant with its parameters replaced by numbers: every expression and
        dead-zone becomes numeric, for linearisation and analysis (its Functions keep the ``p``
        input, now empty).

        Parameters
        ----------
        values : array_like (np,)
            In the order of :attr:`parameter_names`.

        Returns
        -------
        StrictFeedbackPlant
        """
        values = np.asarray(values, dtype=float).reshape(-1)
        if values.size != self.np:
            raise ValueError(f"StrictFeedbackPlant.bind: {values.size} values for {self.np} parameters")
        if self.np == 0:
            return self

        def num(expr):
            expr = ca.substitute(ca.SX(expr), self.p, ca.DM(values))
            return float(ca.evalf(expr)) if expr.is_constant() else expr

        chains = [Chain(c.states, tuple(num(e) for e in c.f), tuple(num(e) for e in c.g),
                        tuple(num(e) for e in c.delta),
                        DeadZone(*(num(getattr(c.deadzone, k)) for k in ("s_r", "s_l", "h_r", "h_l"))),
                        c.name) for c in self.chains]
        return StrictFeedbackPlant(self.x, self.t, chains)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the runtime parameters ``p`` (the symbols' names), in order."""
        return self._parameter_names

    @property
    def np(self) -> int:
        """Number of runtime parameters."""
        return self.p.numel()

    @property
    def output_states(self) -> list[int]:
        """Index of each chain's output ``y_j = x_{j,1}``."""
        return [c.states[0] for c in self.chains]
