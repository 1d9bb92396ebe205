"""Strict-feedback plant of one or more chains, eq. (1).

Chain j: ``x_{j,i}' = f_{j,i}(x) + g_{j,i}(x) x_{j,i+1} + delta_{j,i}(t)`` for ``i < n`` and
``x_{j,n}' = f_{j,n}(x) + g_{j,n}(x) Uz_j(u_j) + delta_{j,n}(t)``, output ``y_j = x_{j,1}``.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .deadzone import DeadZone, deadzone

__all__ = ["Chain", "StrictFeedbackPlant", "BOUND_KEPT"]

#: Parameter values whose bound plant :meth:`StrictFeedbackPlant.bind` keeps, per plant.
BOUND_KEPT = 4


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
        if not isinstance(self.deadzone, DeadZone):
            raise ValueError(f"Chain[{self.name}].deadzone: must be an nnbs.symbolic.DeadZone, "
                             f"got {type(self.deadzone).__name__}")
        for field in ("f", "g", "delta"):
            terms = getattr(self, field)
            if isinstance(terms, (str, bytes)) or not hasattr(terms, "__len__") or len(terms) != n:
                got = f"{len(terms)}" if hasattr(terms, "__len__") else type(terms).__name__
                raise ValueError(f"Chain[{self.name}].{field}: needs {n} expressions (one per state), got {got}")
            for i, term in enumerate(terms):
                _check_term(term, f"Chain[{self.name}].{field} of step {i + 1}")

    @property
    def order(self) -> int:
        """Chain order ``n``."""
        return len(self.states)


def _check_term(term, label: str) -> None:
    """A term of (1): a finite number, or a scalar SX expression with no non-finite constant."""
    if isinstance(term, bool) or not isinstance(term, (int, float, np.integer, np.floating, ca.SX, ca.DM)):
        kind = "an MX expression (build the plant from ca.SX symbols)" if isinstance(term, ca.MX) \
            else type(term).__name__
        raise ValueError(f"{label}: must be a number or a scalar CasADi SX expression, got {kind}")
    expr = ca.SX(term)
    if not expr.is_scalar():
        raise ValueError(f"{label}: must be a scalar, got shape {expr.shape}")
    if _has_nonfinite_constant(expr):
        raise ValueError(f"{label} = {str(expr)[:60]} holds a non-finite constant (NaN or inf): a "
                         "math-module function (math.sin, math.exp, ...) applied to a CasADi symbol "
                         "returns NaN; use casadi.sin, casadi.exp, ... instead")


def _has_nonfinite_constant(expr: ca.SX) -> bool:
    """Whether the graph of the scalar ``expr`` has a NaN or infinite constant node."""
    seen, stack = set(), [expr]
    while stack:
        e = stack.pop()
        key = e.element_hash()
        if key in seen:
            continue
        seen.add(key)
        if e.is_constant():
            if not np.isfinite(float(ca.evalf(e))):
                return True
        elif not e.is_symbolic():
            stack.extend(e.dep(i) for i in range(e.n_dep()))
    return False


def _symbol_column(value, label: str, scalar: bool = False) -> ca.SX:
    """``value`` as a column of distinct SX symbols (``ca.SX.sym``), or a one-line error."""
    if not isinstance(value, ca.SX):
        kind = "MX symbols" if isinstance(value, ca.MX) else type(value).__name__
        raise ValueError(f"{label}: must be a column of scalar CasADi SX symbols (ca.SX.sym), got {kind}")
    column = ca.vec(value)
    names = [column[k] for k in range(column.numel())]
    if not all(e.is_symbolic() for e in names):
        raise ValueError(f"{label}: must be a column of scalar symbols (ca.SX.sym), not expressions: {value}")
    if len({e.element_hash() for e in names}) != len(names):
        raise ValueError(f"{label}: the symbols must be distinct, got {value}")
    if scalar and column.numel() != 1:
        raise ValueError(f"{label}: must be one scalar symbol, got {column.numel()}")
    return column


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
        x = _symbol_column(x, "StrictFeedbackPlant.x")
        t = _symbol_column(t, "StrictFeedbackPlant.t", scalar=True)
        self.x, self.t = x, t
        self.p = ca.SX(0, 1) if p is None else _symbol_column(p, "StrictFeedbackPlant.p")
        self.chains: tuple[Chain, ...] = tuple(chains)
        self.nx = x.numel()
        self.nu = len(self.chains)
        for j, chain in enumerate(self.chains):
            if not isinstance(chain, Chain):
                raise ValueError(f"StrictFeedbackPlant.chains[{j}]: must be an nnbs.symbolic.Chain, "
                                 f"got {type(chain).__name__}")
        # read once: each name is a CasADi call (a problem's parameter vector is read by name)
        self._parameter_names = names = tuple(self.p[k].name() for k in range(self.p.numel()))
        if len(set(names)) != len(names):
            raise ValueError(f"StrictFeedbackPlant.p: parameter names {names} must be distinct")
        used = sorted(s for c in self.chains for s in c.states)
        if used != list(range(self.nx)):
            raise ValueError(f"StrictFeedbackPlant.chains: state indices {used} must cover 0..{self.nx - 1} once each")
        self._check_free_symbols()
        self._bound: dict[bytes, StrictFeedbackPlant] = {}     # bind's last results, by value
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

    def _terms(self):
        """``(label, expression)`` of every term of (1) and every dead-zone number."""
        for chain in self.chains:
            for field in ("f", "g", "delta"):
                for i, term in enumerate(getattr(chain, field)):
                    yield f"Chain[{chain.name}].{field} of step {i + 1}", ca.SX(term)
            for key in ("s_r", "s_l", "h_r", "h_l"):
                yield f"Chain[{chain.name}].deadzone.{key}", ca.SX(getattr(chain.deadzone, key))

    def _check_free_symbols(self) -> None:
        """Every symbol of a term is one of the plant's x, t or p."""
        known = {e.element_hash() for e in (*ca.vertsplit(self.x), self.t, *ca.vertsplit(self.p))}
        for label, expr in self._terms():
            free = [str(v) for v in ca.symvar(expr) if v.element_hash() not in known]
            if free:
                raise ValueError(f"StrictFeedbackPlant: {label} uses {', '.join(free)}, not among the "
                                 "plant's x, t or p: add it to p (a runtime parameter) or use a number")

    def nonfinite_terms(self, x, t: float, p) -> list[str]:
        """The terms of (1) (f, g, delta of each chain and step) that are NaN or infinite at a point.

        Parameters
        ----------
        x : array_like (nx,)
            State (plant units).
        t : float
            Time, s.
        p : array_like (np,)
            Parameter values, in the order of :attr:`parameter_names`.

        Returns
        -------
        list of str
            Their labels (``"Chain[y].g of step 3"``), in order.
        """
        labels, exprs = zip(*((k, v) for k, v in self._terms() if ".deadzone." not in k))
        values = ca.Function("terms", [self.x, self.t, self.p], [ca.vertcat(*exprs)])(x, t, p)
        return [label for label, v in zip(labels, np.array(values).ravel()) if not np.isfinite(v)]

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
            The same object for the same values as one of the last :data:`BOUND_KEPT` calls
            (binding takes about 11 ms for the quadrotor; a study binds the same values for
            every trial).
        """
        values = np.asarray(values, dtype=float).reshape(-1)
        if values.size != self.np:
            raise ValueError(f"StrictFeedbackPlant.bind: {values.size} values for {self.np} parameters")
        if self.np == 0:
            return self
        key = values.tobytes()
        if key not in self._bound:
            if len(self._bound) >= BOUND_KEPT:
                self._bound.pop(next(iter(self._bound)))
            self._bound[key] = self._bind(values)
        return self._bound[key]

    def _bind(self, values: np.ndarray) -> "StrictFeedbackPlant":
        """The plant with ``values`` (np,) in place of its parameters (see :meth:`bind`)."""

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
