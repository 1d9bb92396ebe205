"""RBFNN adaptive backstepping controller: eqs. (7), (11), (17), (22), read as the README's
deviations list says, with the optional finite-time term ``-k_i sig(z_i)^gamma`` in (11), (17)
(:mod:`nnbs.symbolic.finite_time`): the chain designs and the controller's CasADi Functions.

The laws of one chain are in :mod:`nnbs.symbolic.laws`, the adaptive laws (22) in
:mod:`nnbs.symbolic.adaptation`, the weight-vector layout in :mod:`nnbs.symbolic.layout`.
"""
from __future__ import annotations

import math
from dataclasses import replace
from functools import cached_property
from typing import Mapping

import casadi as ca
import numpy as np

from .adaptation import chain_weight_updates
from .chain import NN_INPUTS, ChainController, ChainGroup, nn_input_dim
from .gains import GAIN_FIELDS, chain_gain_offsets, gain_names, gain_values, gain_vector
from .laws import chain_laws
from .layout import WeightBlock, WeightLayout

__all__ = ["NN_INPUTS", "nn_input_dim", "ChainController", "ChainGroup", "WeightBlock", "WeightLayout",
           "Controller"]

class Controller:
    """The controller (README, Deviations) for one or more chains, as CasADi Functions.

    Parameters
    ----------
    chains : sequence of ChainController
        The chain designs (chain j tracks ``r[j]`` and commands ``u[j]``).
    nx : int
        Plant state dimension.
    projection : bool
        Keep ``W^T Theta`` from being pushed below ``g_min`` (README, Deviations).
    coupling : bool
        Add the backstepping cross term ``-G^_{i-1} z_{i-1}`` in step ``i >= 2``.

    Attributes
    ----------
    layout : WeightLayout
        The weight vector's layout (``layout.nw`` weights).
    nr, nu, nsteps : int
        References and inputs (one per chain) and steps of all chains.
    control, adaptation : casadi.Function
        Named inputs ``x`` (nx), ``r`` (nr), ``w`` (nw): ``control -> u (nu), z, alpha, F_hat,
        G_hat`` (z, F_hat, G_hat: one entry per step of every chain; alpha: steps 1..n-1 of every
        chain); ``adaptation -> w_dot``. :meth:`step` gives ``step(Ts) -> u, w_next``.
    gain_names : tuple of str
        The keys of the gain vector (:mod:`nnbs.symbolic.gains`: ``channel.<chain>.K[i]``, ...).
    """

    def __init__(self, chains, nx: int, *, projection: bool = False, coupling: bool = False) -> None:
        self.chains: tuple[ChainController, ...] = tuple(chains)
        self.nx = int(nx)
        self.projection = bool(projection)
        self.coupling = bool(coupling)
        if not self.chains:
            raise ValueError("Controller.chains: needs at least one chain")
        for j, chain in enumerate(self.chains):
            if not isinstance(chain, ChainController):
                raise ValueError(f"Controller.chains[{j}]: must be an nnbs.symbolic.ChainController, "
                                 f"got {type(chain).__name__}")
        used = [s for c in self.chains for s in c.states]
        if len(set(used)) != len(used) or min(used) < 0 or max(used) >= self.nx:
            raise ValueError(f"Controller.chains: state indices {used} must be distinct and in [0, {self.nx})")
        self.layout = WeightLayout(self.chains)
        self.gain_names: tuple[str, ...] = gain_names(self.chains)
        self._structure = (self.nx, self.projection, self.coupling, tuple(
            (c.name, c.states, c.inputs, c.include_reference,
             None if c.finite_time is None else (c.finite_time.k, c.finite_time.gamma),
             tuple((b.centres.tobytes(), b.centres.shape, b.widths.tobytes(), b.bias) for b in c.basis))
            for c in self.chains))
        self._gain_steps: dict[float, ca.Function] = {}
        self.nr = self.nu = len(self.chains)
        self.nsteps = sum(c.order for c in self.chains)
        self._sym = (ca.SX.sym("x", self.nx), ca.SX.sym("r", self.nr), ca.SX.sym("w", self.layout.nw))

    # Built when first used: a with_gains copy (a tuning trial) is checked through the Functions
    # of its structure (nnbs.symbolic.linearize) and run on the compiled loop, without these.
    @cached_property
    def control(self) -> ca.Function:
        """``(x, r, w) -> (u, z, alpha, F_hat, G_hat)`` (see the class docstring)."""
        e = self._expr
        return ca.Function("control", [*self._sym], [e["u"], e["z"], e["alpha"], e["F_hat"], e["G_hat"]],
                           ["x", "r", "w"], ["u", "z", "alpha", "F_hat", "G_hat"], {"cse": True})

    @cached_property
    def adaptation(self) -> ca.Function:
        """``(x, r, w) -> w_dot`` (see the class docstring)."""
        return ca.Function("adaptation", [*self._sym], [self._expr["w_dot"]], ["x", "r", "w"], ["w_dot"],
                           {"cse": True})

    @property
    def structure(self) -> tuple:
        """Everything the controller's math is made of but its gains (hashable): controllers
        with equal structures have the same :meth:`gain_step`, e.g. one and its
        :meth:`with_gains` copies."""
        return self._structure

    @property
    def gains(self) -> np.ndarray:
        """The controller's own gains as a vector (the order of :attr:`gain_names`)."""
        return gain_values(self.chains)

    def gain_vector(self, values: Mapping[str, float]) -> np.ndarray:
        """The controller's gains with some entries replaced.

        Parameters
        ----------
        values : mapping of str to float
            Gain key (:attr:`gain_names`) -> value: K > 0 (1/s), g_min >= 0, beta, xi, eta >= 0.

        Returns
        -------
        ndarray (len(gain_names),)
            Raises ``ValueError`` naming the key (unknown or out of range).
        """
        return gain_vector(self.chains, values)

    def with_gains(self, values: Mapping[str, float]) -> Controller:
        """A controller of the same structure with some gains changed (its own constants, e.g.
        for code generation).

        Parameters
        ----------
        values : mapping of str to float
            As :meth:`gain_vector`.

        Returns
        -------
        Controller
        """
        g = self.gain_vector(values)
        chains = []
        for chain, start in zip(self.chains, chain_gain_offsets(self.chains)):
            n = chain.order
            chains.append(replace(chain, **{f: tuple(g[start + k * n:start + (k + 1) * n])
                                            for k, f in enumerate(GAIN_FIELDS)}))
        return Controller(chains, self.nx, projection=self.projection, coupling=self.coupling)

    def gain_step(self, Ts: float) -> ca.Function:
        """The sampled-data step of :meth:`step` with the gains as an input (what the compiled
        loop runs, so that other gains never recompile it).

        Parameters
        ----------
        Ts : float
            Sample time, s (> 0).

        Returns
        -------
        casadi.Function
            ``(x (nx), r (nr), w (nw), g (len(gain_names))) -> (u (nu), w_next (nw), z, G_hat)``
            (z, G_hat: one entry per step of every chain), SX; with ``g =`` :attr:`gains` the
            outputs are those of :meth:`step` and ``control`` bit for bit (the same
            operations on the same numbers).
        """
        if not (math.isfinite(Ts) and Ts > 0):
            raise ValueError(f"Controller.gain_step: Ts = {Ts}: must be finite and > 0 (seconds)")
        if Ts not in self._gain_steps:
            x, r, w = self._sym
            g = ca.SX.sym("g", len(self.gain_names))
            out = self.gain_laws(x, r, w, g, Ts)
            self._gain_steps[Ts] = ca.Function(
                "gain_step", [x, r, w, g], [ca.vertcat(*out[k]) for k in ("u", "w_next", "z", "G_hat")],
                ["x", "r", "w", "g"], ["u", "w_next", "z", "G_hat"], {"cse": True})
        return self._gain_steps[Ts]

    def gain_laws(self, x: ca.SX, r: ca.SX, w: ca.SX, g: ca.SX, Ts: float | None = None) -> dict[str, list]:
        """Eqs. (17), (22) with the gains as symbols (for :meth:`gain_step`, and Jacobians for any
        gains): with ``g =`` :attr:`gains`, the operations of ``control`` and ``adaptation``.

        Parameters
        ----------
        x, r, w : casadi.SX
            Symbols (nx), (nr), (nw).
        g : casadi.SX
            Symbols (len(gain_names)), in :attr:`gain_names` order.
        Ts : float, optional
            With it, the weights' Euler step ``w_next`` in place of ``w_dot``.

        Returns
        -------
        dict of str to list of casadi.SX
            Per chain, in order: ``u``, ``z``, ``F_hat``, ``G_hat`` and ``w_dot`` (or ``w_next``).
        """
        out = {k: [] for k in ("u", "w_dot" if Ts is None else "w_next", "z", "F_hat", "G_hat")}
        for j, (chain, start) in enumerate(zip(self.chains, chain_gain_offsets(self.chains))):
            n = chain.order
            K, g_min, beta, xi, eta = ([g[start + k * n + i] for i in range(n)] for k in range(len(GAIN_FIELDS)))
            xs, VW = self._chain_inputs(j, x, w)
            ft = chain.finite_time
            laws = chain_laws(chain, xs, r[j], VW, K, g_min, self.coupling,
                              None if ft is None else (ft.k, ft.gamma))
            out["u"].append(laws["u"])
            out["w_dot" if Ts is None else "w_next"] += chain_weight_updates(laws, xs, VW, g_min, beta, xi, eta,
                                                                             self.projection, Ts)
            for key in ("z", "F_hat", "G_hat"):
                out[key] += laws[key]
        return out

    def floor_weights(self) -> np.ndarray:
        """Initial weights (nw,) with every ``G^`` on its floor: the bias entry of each ``W_i``
        equals ``g_min_i`` (so ``G^(0) = g_min``), everything else 0; all zero for steps without
        a bias basis.

        Returns
        -------
        ndarray (nw,)
        """
        parts = {}
        for j, chain in enumerate(self.chains):
            for i, basis in enumerate(chain.basis, start=1):
                if basis.bias:
                    block = np.zeros(basis.size)
                    block[-1] = chain.g_min[i - 1]
                    parts[(j, i, "W")] = block
        return self.layout.pack(parts)

    def step(self, Ts: float) -> ca.Function:
        """Sampled-data step (README, Deviations): ``u`` from the current weights, then one
        forward-Euler weight update ``w_next = w + Ts w_dot``.

        Parameters
        ----------
        Ts : float
            Sample time, s (> 0).

        Returns
        -------
        casadi.Function
            ``step(x (nx), r (nr), w (nw)) -> (u (nu), w_next (nw))``, SX.
        """
        if not (math.isfinite(Ts) and Ts > 0):
            raise ValueError(f"Controller.step: Ts = {Ts}: must be finite and > 0 (seconds)")
        x, r, w = self._sym
        e = self._expr
        w_next = []
        for chain, (laws, xs, VW) in zip(self.chains, self._chain_parts):
            w_next += chain_weight_updates(laws, xs, VW, chain.g_min, chain.beta, chain.xi,
                                           chain.eta, self.projection, Ts)
        return ca.Function("step", [x, r, w], [e["u"], ca.vertcat(*w_next)],
                           ["x", "r", "w"], ["u", "w_next"], {"cse": True})

    def step_mx(self, Ts: float, name: str = "step") -> ca.Function:
        """The sampled-data step of :meth:`step` (same inputs, outputs and math) as a compact MX
        graph for code generation: chains of the same structure (order, NN inputs, bases) share
        one chain Function, ``map``-ped over them with the per-chain gains and rates as a
        parameter column, and ``Theta`` is computed with vector operations over the nodes, so
        generated C has loops where :meth:`step` has unrolled scalars.

        Parameters
        ----------
        Ts : float
            Sample time, s (> 0).
        name : str
            The Function's name.

        Returns
        -------
        casadi.Function
            ``(x, r, w) -> (u, w_next)``, MX.
        """
        if not (math.isfinite(Ts) and Ts > 0):
            raise ValueError(f"Controller.step_mx: Ts = {Ts}: must be finite and > 0 (seconds)")
        x = ca.MX.sym("x", self.nx)
        r = ca.MX.sym("r", self.nr)
        w = ca.MX.sym("w", self.layout.nw)
        u_parts, w_parts, order = [], [], []
        for g in self.chain_groups(Ts):
            group, weights = g.chains, g.weights
            n, m = self.chains[group[0]].order, len(group)
            states = [s for j in group for s in self.chains[j].states]
            _, u_g, w_g = g.function.map(m)(ca.reshape(x[states], n, m), r[group].T,
                                            ca.reshape(w[weights], len(weights) // m, m), ca.DM(g.parameters.T))
            u_parts.append(u_g.T)
            w_parts.append(ca.vec(w_g))
            order.append((group, weights))
        u, w_next = ca.vertcat(*u_parts), ca.vertcat(*w_parts)
        chain_order = [j for group, _ in order for j in group]
        if chain_order != sorted(chain_order):                       # back to layout order
            u = u[list(np.argsort(chain_order))]
            w_next = w_next[list(np.argsort([k for _, weights in order for k in weights]))]
        return ca.Function(name, [x, r, w], [u, w_next], ["x", "r", "w"], ["u", "w_next"],
                           {"cse": True})

    def chain_groups(self, Ts: float) -> list[ChainGroup]:
        """The chains grouped by structure, in order of first use, each with its step Function
        at sample time ``Ts`` (s): the pieces of :meth:`step_mx`, and what code generation loops
        over instead of a ``map`` (no copies of the mapped outputs).

        Parameters
        ----------
        Ts : float
            Sample time, s (> 0).

        Returns
        -------
        list of ChainGroup
        """
        if not (math.isfinite(Ts) and Ts > 0):
            raise ValueError(f"Controller.chain_groups: Ts = {Ts}: must be finite and > 0 (seconds)")
        out = []
        for group in self._structure_groups():
            weights = [k for j in group for b in self.layout.blocks if b.chain == j
                       for k in range(b.start, b.start + b.size)]
            params = np.array([[*c.K, *c.g_min, *c.beta, *c.xi, *c.eta, *_finite_time_params(c)]
                               for c in (self.chains[j] for j in group)])
            out.append(ChainGroup(self._chain_step(self.chains[group[0]], Ts), group, weights, params))
        return out

    def _structure_groups(self) -> list[list[int]]:
        """Chain indices grouped by structure (order, NN inputs, bases, finite-time option on or
        off), in order of first use."""
        groups: dict[tuple, list[int]] = {}
        for j, c in enumerate(self.chains):
            key = (c.order, c.inputs, c.include_reference, c.finite_time is not None,
                   tuple((b.centres.tobytes(), b.centres.shape, b.widths.tobytes(), b.bias)
                         for b in c.basis))
            groups.setdefault(key, []).append(j)
        return list(groups.values())

    def _chain_step(self, chain: ChainController, Ts: float) -> ca.Function:
        """One chain's sampled-data step as an SX Function (scalar code, CSE: both steps of a
        chain with the same input share one ``Theta``): ``(xs (n), r, w_c (chain weights),
        p (5n) = [K; g_min; beta; xi; eta]) -> (theta, u, w_c_next)``, with the finite-time
        option ``p (6n + 1) = [...; k; gamma]``; the bases are constants."""
        n = chain.order
        xs_sym = ca.SX.sym("xs", n)
        r = ca.SX.sym("r")
        sizes = [b.size for b in chain.basis]
        w = ca.SX.sym("w", 2 * sum(sizes))
        p = ca.SX.sym("p", 5 * n + len(_finite_time_params(chain)))
        K, g_min, beta, xi, eta = (p[k * n:(k + 1) * n] for k in range(5))
        ft = (p[5 * n:6 * n], p[6 * n]) if chain.finite_time is not None else None
        xs = [xs_sym[i] for i in range(n)]
        starts = np.cumsum([0] + [2 * s for s in sizes])
        VW = [(w[a:a + s], w[a + s:a + 2 * s]) for a, s in zip(starts, sizes)]
        laws = chain_laws(chain, xs, r, VW, K, g_min, self.coupling, ft)
        w_next = chain_weight_updates(laws, xs, VW, g_min, beta, xi, eta, self.projection, Ts)
        # Theta first: CasADi orders the algorithm depth-first by output, so every exp comes
        # before the sums (few values live across the calls; the caller leaves it unused)
        return ca.Function(f"chain_{chain.name}", [xs_sym, r, w, p],
                           [ca.vertcat(*laws["theta"]), laws["u"], ca.vertcat(*w_next)],
                           ["xs", "r", "w", "p"], ["theta", "u", "w_next"], {"cse": True})

    def _chain_inputs(self, j: int, x, w) -> tuple[list, list]:
        """Chain ``j``'s states and its weights ``(V_i, W_i)`` per step, from ``x`` and ``w``."""
        chain = self.chains[j]
        VW = [(w[self.layout.block(j, i, "V").slice], w[self.layout.block(j, i, "W").slice])
              for i in range(1, chain.order + 1)]
        return [x[s] for s in chain.states], VW

    @cached_property
    def _expr(self) -> dict:
        """Eqs. (7), (11), (17), (22) for every chain, as SX expressions of :attr:`_sym`."""
        x, r, w = self._sym
        out = {k: [] for k in ("u", "z", "alpha", "F_hat", "G_hat", "w_dot")}
        parts = []           # per chain (laws, xs, VW): step() builds its Euler update from these
        for j, chain in enumerate(self.chains):
            xs, VW = self._chain_inputs(j, x, w)
            ft = chain.finite_time
            laws = chain_laws(chain, xs, r[j], VW, chain.K, chain.g_min, self.coupling,
                              None if ft is None else (ft.k, ft.gamma))
            for key in ("z", "alpha", "F_hat", "G_hat"):
                out[key] += laws[key]
            out["u"].append(laws["u"])
            out["w_dot"] += chain_weight_updates(laws, xs, VW, chain.g_min, chain.beta, chain.xi,
                                                 chain.eta, self.projection)
            parts.append((laws, xs, VW))
        self._chain_parts = parts          # whole, even if two threads build the laws at once
        return {k: ca.vertcat(*v) if v else ca.SX(0, 1) for k, v in out.items()}


def _finite_time_params(chain: ChainController) -> tuple[float, ...]:
    """The finite-time entries of a chain's parameter row: ``(k_1..k_n, gamma)``, or ``()``."""
    ft = chain.finite_time
    return () if ft is None else (*ft.k, ft.gamma)
