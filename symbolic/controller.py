"""RBFNN adaptive backstepping controller: eqs. (7), (11), (17), (22), read as the README's deviations list says, with the
optional finite-time term ``-k_i sig(z_i)^gamma`` in (11), (17) (:mod:`nnbs.symbolic.finite_time`).

Weight-vector layout (the one place it is defined; :class:`WeightLayout` packs/unpacks it):
chains in the order given; within a chain, steps ``i = 1..n``; within a step, first ``V_i``
(weights of ``F^_i``, ``size`` entries) then ``W_i`` (weights of ``G^_i``, ``size`` entries),
where ``size`` is that step's basis size (nodes, plus one for a bias basis, which is last).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .finite_time import FiniteTime, sig_power
from .rbf import RBFBasis

__all__ = ["NN_INPUTS", "nn_input_dim", "ChainController", "WeightBlock", "WeightLayout", "Controller"]

#: Choices for the RBF input ``X_i`` of step ``i`` (README, Deviations: the paper leaves it open).
NN_INPUTS = ("chain_states", "leading_states", "errors")


@dataclass(frozen=True, eq=False)
class ChainController:
    """Design of one chain's controller (order ``n = len(states)``).

    ``states``: indices into ``x`` of ``x_{j,1}..x_{j,n}``. ``K``, ``g_min``, ``beta``, ``xi``,
    ``eta``: one value per step, or one number for every step (gain > 0, G^ floor >= 0, rates
    >= 0). ``basis``: one :class:`RBFBasis` per step, or one shared by every step. ``inputs``: the NN input ``X_i`` of step i: ``"chain_states"``
    (``x_{j,1..n}``), ``"leading_states"`` (``x_{j,1..i}``) or ``"errors"`` (``z_1..z_i``);
    ``include_reference`` appends ``r``. The basis dimension must match. ``finite_time``: None
    (the paper's laws) or a :class:`~nnbs.symbolic.finite_time.FiniteTime` (``k`` one per step), which
    adds ``-k_i sig(z_i)^gamma`` inside the bracket of (11) and (17).
    """

    states: tuple[int, ...]
    K: tuple[float, ...]
    g_min: tuple[float, ...]
    beta: tuple[float, ...]
    xi: tuple[float, ...]
    eta: tuple[float, ...]
    basis: tuple[RBFBasis, ...]
    inputs: str = "chain_states"
    include_reference: bool = False
    name: str = "chain"
    finite_time: FiniteTime | None = None

    def __post_init__(self) -> None:
        n = len(self.states)
        if n < 1:
            raise ValueError(f"ChainController[{self.name}].states: needs at least one state")
        for fname, low, strict in (("K", 0.0, True), ("g_min", 0.0, False), ("beta", 0.0, False),
                                   ("xi", 0.0, False), ("eta", 0.0, False)):
            raw = getattr(self, fname)
            values = (float(raw),) * n if isinstance(raw, numbers.Real) else tuple(float(v) for v in raw)
            if len(values) != n:
                raise ValueError(f"ChainController[{self.name}].{fname}: needs {n} values "
                                 f"(one per step), got {len(values)}")
            for v in values:
                if not math.isfinite(v) or v < low or (strict and v == low):
                    raise ValueError(f"ChainController[{self.name}].{fname} = {v}: must be finite "
                                     f"and {'>' if strict else '>='} {low}")
            object.__setattr__(self, fname, values)
        object.__setattr__(self, "states", tuple(int(s) for s in self.states))
        object.__setattr__(self, "basis", (self.basis,) * n if isinstance(self.basis, RBFBasis)
                           else tuple(self.basis))
        if len(self.basis) != n:
            raise ValueError(f"ChainController[{self.name}].basis: needs {n} bases, got {len(self.basis)}")
        if self.finite_time is not None and len(self.finite_time.k) != n:
            raise ValueError(f"ChainController[{self.name}].finite_time.k: needs {n} values "
                             f"(one per step), got {len(self.finite_time.k)}")
        if self.inputs not in NN_INPUTS:
            raise ValueError(f"ChainController[{self.name}].inputs = {self.inputs!r}: must be one of {NN_INPUTS}")
        for i, basis in enumerate(self.basis):
            expected = self.input_dim(i)
            if basis.dim != expected:
                raise ValueError(f"ChainController[{self.name}].basis[{i}]: dim {basis.dim}, but "
                                 f"inputs={self.inputs!r} gives X_{i + 1} of dim {expected}")

    @property
    def order(self) -> int:
        """Chain order ``n``."""
        return len(self.states)

    def input_dim(self, i: int) -> int:
        """Dimension of the NN input of step ``i`` (0-based)."""
        return nn_input_dim(self.inputs, self.order, i, self.include_reference)


def nn_input_dim(inputs: str, order: int, i: int, include_reference: bool) -> int:
    """Dimension of the NN input ``X_i`` of 0-based step ``i`` of a chain of ``order``."""
    return (order if inputs == "chain_states" else i + 1) + int(include_reference)


@dataclass(frozen=True)
class WeightBlock:
    """One estimate's weights: ``kind`` "V" (F^) or "W" (G^) of step ``step`` (1-based) of chain
    ``chain`` (0-based), stored at ``w[start:start + size]``."""

    chain: int
    chain_name: str
    step: int
    kind: str
    start: int
    size: int

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


class WeightLayout:
    """The weight-vector layout of a controller (see the module docstring) with pack/unpack."""

    def __init__(self, chains: tuple[ChainController, ...]) -> None:
        blocks, start = [], 0
        for j, chain in enumerate(chains):
            for i, basis in enumerate(chain.basis, start=1):
                for kind in ("V", "W"):
                    blocks.append(WeightBlock(j, chain.name, i, kind, start, basis.size))
                    start += basis.size
        self.blocks: tuple[WeightBlock, ...] = tuple(blocks)
        self.nw: int = start
        self._index = {(b.chain, b.step, b.kind): b for b in self.blocks}
        self._names = {c.name: j for j, c in enumerate(chains)}

    def block(self, chain: int | str, step: int, kind: str) -> WeightBlock:
        """The block of ``kind`` ("V" or "W") of 1-based ``step`` of ``chain`` (0-based index or
        chain name)."""
        index = self._names.get(chain, chain) if isinstance(chain, str) else chain
        block = self._index.get((index, step, kind))
        if block is None:
            raise KeyError(f"weight block {(chain, step, kind)!r}: no such block (chains "
                           f"{list(self._names)} or 0..{len(self._names) - 1}, steps from 1, kind 'V' or 'W')")
        return block

    def unpack(self, w) -> dict[tuple[int, int, str], np.ndarray]:
        """Split a weight vector (nw,) into ``{(chain, step, kind): array}``."""
        w = np.asarray(w, dtype=float).reshape(-1)
        if w.size != self.nw:
            raise ValueError(f"weight vector has {w.size} entries, layout needs {self.nw}")
        return {(b.chain, b.step, b.kind): w[b.slice].copy() for b in self.blocks}

    def pack(self, parts) -> np.ndarray:
        """Assemble a weight vector (nw,) from ``{(chain, step, kind): values}`` (chain: 0-based
        index or name; values: one number for the whole block or ``size`` numbers); missing
        blocks are 0."""
        w = np.zeros(self.nw)
        for key, values in parts.items():
            block = self.block(*key)
            try:
                w[block.slice] = np.broadcast_to(np.asarray(values, dtype=float), (block.size,))
            except ValueError:
                raise ValueError(f"weights {key!r}: need one number or {block.size} (the block's "
                                 f"size), got {np.size(values)}") from None
        return w

    def labels(self) -> list[str]:
        """One label per weight, e.g. ``"z.2.W[9]"`` (chain name, step, kind, entry)."""
        return [f"{b.chain_name}.{b.step}.{b.kind}[{k}]" for b in self.blocks for k in range(b.size)]


def _nn_input(chain: ChainController, i: int, xs: list, zs: list, r):
    """NN input ``X_i`` of 0-based step ``i`` (README, Deviations: the paper leaves it open)."""
    if chain.inputs == "chain_states":
        parts = list(xs)
    elif chain.inputs == "leading_states":
        parts = xs[: i + 1]
    else:
        parts = zs[: i + 1]
    if chain.include_reference:
        parts = parts + [r]
    return ca.vertcat(*parts)


class Controller:
    """The controller (README, Deviations) for one or more chains, as CasADi Functions.

    ``chains``: the chain designs (chain j tracks ``r[j]`` and commands ``u[j]``); ``nx``: plant
    state dimension; ``projection``: keep ``W^T Theta`` from being pushed below ``g_min``;
    ``coupling``: add the backstepping cross term ``-G^_{i-1} z_{i-1}`` in step ``i >= 2``.

    Functions (named inputs ``x`` (nx), ``r`` (nr), ``w`` (nw)):
    ``control -> u (nu), z, alpha, F_hat, G_hat`` (z, F_hat, G_hat: one entry per step of every
    chain; alpha: steps 1..n-1 of every chain); ``adaptation -> w_dot``; ``step(Ts) -> u, w_next``.
    """

    def __init__(self, chains, nx: int, *, projection: bool = False, coupling: bool = False) -> None:
        self.chains: tuple[ChainController, ...] = tuple(chains)
        self.nx = int(nx)
        self.projection = bool(projection)
        self.coupling = bool(coupling)
        used = [s for c in self.chains for s in c.states]
        if not self.chains:
            raise ValueError("Controller.chains: needs at least one chain")
        if len(set(used)) != len(used) or min(used) < 0 or max(used) >= self.nx:
            raise ValueError(f"Controller.chains: state indices {used} must be distinct and in [0, {self.nx})")
        self.layout = WeightLayout(self.chains)
        self.nr = self.nu = len(self.chains)
        self.nsteps = sum(c.order for c in self.chains)
        x = ca.SX.sym("x", self.nx)
        r = ca.SX.sym("r", self.nr)
        w = ca.SX.sym("w", self.layout.nw)
        self._sym = (x, r, w)
        self._expr = self._laws(x, r, w)
        opts = {"cse": True}
        e = self._expr
        self.control = ca.Function(
            "control", [x, r, w], [e["u"], e["z"], e["alpha"], e["F_hat"], e["G_hat"]],
            ["x", "r", "w"], ["u", "z", "alpha", "F_hat", "G_hat"], opts)
        self.adaptation = ca.Function("adaptation", [x, r, w], [e["w_dot"]],
                                      ["x", "r", "w"], ["w_dot"], opts)

    def floor_weights(self) -> np.ndarray:
        """Initial weights (nw,) with every ``G^`` on its floor: the bias entry of each ``W_i``
        equals ``g_min_i`` (so ``G^(0) = g_min``), everything else 0; all zero for steps without
        a bias basis."""
        parts = {}
        for j, chain in enumerate(self.chains):
            for i, basis in enumerate(chain.basis, start=1):
                if basis.bias:
                    block = np.zeros(basis.size)
                    block[-1] = chain.g_min[i - 1]
                    parts[(j, i, "W")] = block
        return self.layout.pack(parts)

    def step(self, Ts: float) -> ca.Function:
        """Sampled-data step (README, Deviations): ``u`` from the current weights, then one forward-Euler
        weight update ``w_next = w + Ts w_dot``. ``Ts`` in seconds, > 0."""
        if not (math.isfinite(Ts) and Ts > 0):
            raise ValueError(f"Controller.step: Ts = {Ts}: must be finite and > 0 (seconds)")
        x, r, w = self._sym
        e = self._expr
        w_next = []
        for chain, (laws, xs, VW) in zip(self.chains, self._chain_parts):
            w_next += _chain_weight_updates(laws, xs, VW, chain.g_min, chain.beta, chain.xi,
                                            chain.eta, self.projection, Ts)
        return ca.Function("step", [x, r, w], [e["u"], ca.vertcat(*w_next)],
                           ["x", "r", "w"], ["u", "w_next"], {"cse": True})

    def step_mx(self, Ts: float, name: str = "step") -> ca.Function:
        """The sampled-data step of :meth:`step` (same inputs, outputs and math) as a compact MX
        graph for code generation: chains of the same structure (order, NN inputs, bases) share
        one chain Function, ``map``-ped over them with the per-chain gains and rates as a
        parameter column, and ``Theta`` is computed with vector operations over the nodes, so
        generated C has loops where :meth:`step` has unrolled scalars."""
        if not (math.isfinite(Ts) and Ts > 0):
            raise ValueError(f"Controller.step_mx: Ts = {Ts}: must be finite and > 0 (seconds)")
        x = ca.MX.sym("x", self.nx)
        r = ca.MX.sym("r", self.nr)
        w = ca.MX.sym("w", self.layout.nw)
        u_parts, w_parts, order = [], [], []
        for chain_fun, group, weights, params in self._chain_groups(Ts):
            n, m = self.chains[group[0]].order, len(group)
            states = [s for j in group for s in self.chains[j].states]
            _, u_g, w_g = chain_fun.map(m)(ca.reshape(x[states], n, m), r[group].T,
                                        ca.reshape(w[weights], len(weights) // m, m), ca.DM(params.T))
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

    def _chain_groups(self, Ts: float) -> list[tuple[ca.Function, list[int], list[int], np.ndarray]]:
        """The pieces of :meth:`step_mx`, one per structure group: ``(chain Function of
        :meth:`_chain_step`, chain indices, their weight indices (chain-major), parameter rows
        (one per chain: ``[K, g_min, beta, xi, eta]``, 5n, then with the finite-time option
        ``[k, gamma]``, n + 1))``. Code generation loops over the chains with these instead of a
        ``map`` (no copies of the mapped outputs)."""
        out = []
        for group in self._structure_groups():
            chain_fun = self._chain_step(self.chains[group[0]], Ts)
            weights = [k for j in group for b in self.layout.blocks if b.chain == j
                       for k in range(b.start, b.start + b.size)]
            params = np.array([[*c.K, *c.g_min, *c.beta, *c.xi, *c.eta, *_finite_time_params(c)]
                               for c in (self.chains[j] for j in group)])
            out.append((chain_fun, group, weights, params))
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
        p (5n) = [K; g_min; beta; xi; eta]) -> (u, w_c_next)``, with the finite-time option
        ``p (6n + 1) = [...; k; gamma]``; the bases are constants."""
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
        laws = _chain_laws(chain, xs, r, VW, K, g_min, self.coupling, ft)
        w_next = _chain_weight_updates(laws, xs, VW, g_min, beta, xi, eta, self.projection, Ts)
        # Theta first: CasADi orders the algorithm depth-first by output, so every exp comes
        # before the sums (few values live across the calls; the caller leaves it unused)
        return ca.Function(f"chain_{chain.name}", [xs_sym, r, w, p],
                           [ca.vertcat(*laws["theta"]), laws["u"], ca.vertcat(*w_next)],
                           ["xs", "r", "w", "p"], ["theta", "u", "w_next"], {"cse": True})

    def _laws(self, x, r, w) -> dict:
        """Eqs. (7), (11), (17), (22) for every chain, as SX expressions."""
        out = {k: [] for k in ("u", "z", "alpha", "F_hat", "G_hat", "w_dot")}
        #: per chain ``(laws, xs, VW)``: :meth:`step` builds its Euler update from these
        self._chain_parts = []
        for j, chain in enumerate(self.chains):
            xs = [x[s] for s in chain.states]
            VW = [(w[self.layout.block(j, i, "V").slice], w[self.layout.block(j, i, "W").slice])
                  for i in range(1, chain.order + 1)]
            ft = chain.finite_time
            laws = _chain_laws(chain, xs, r[j], VW, chain.K, chain.g_min, self.coupling,
                               None if ft is None else (ft.k, ft.gamma))
            for key in ("z", "alpha", "F_hat", "G_hat"):
                out[key] += laws[key]
            out["u"].append(laws["u"])
            out["w_dot"] += _chain_weight_updates(laws, xs, VW, chain.g_min, chain.beta, chain.xi,
                                                  chain.eta, self.projection)
            self._chain_parts.append((laws, xs, VW))
        return {k: ca.vertcat(*v) if v else ca.SX(0, 1) for k, v in out.items()}


def _finite_time_params(chain: ChainController) -> tuple[float, ...]:
    """The finite-time entries of a chain's parameter row: ``(k_1..k_n, gamma)``, or ``()``."""
    ft = chain.finite_time
    return () if ft is None else (*ft.k, ft.gamma)


def _chain_laws(chain: ChainController, xs: list, r, VW: list, K, g_min, coupling: bool,
                finite_time=None) -> dict:
    """Eqs. (7), (11), (17) for one chain: ``xs`` its states, ``r`` its reference, ``VW`` the
    ``(V_i, W_i)`` weights per step, ``K``/``g_min`` per step (numbers or SX); ``finite_time``
    None or ``(k per step, gamma)`` (numbers or SX): the term ``-k_i sig(z_i)^gamma`` in the
    bracket, after ``-K_i z_i`` and before the coupling term. Returns per step
    ``z``, ``theta``, ``F_hat``, ``G_raw`` (``W^T Theta``), ``G_hat`` (floored), ``alpha`` (steps
    1..n-1) and the command ``u``."""
    laws = {k: [] for k in ("z", "theta", "F_hat", "G_raw", "G_hat", "alpha")}
    z = xs[0] - r                                                              # eq. (7)
    for i in range(chain.order):
        laws["z"].append(z)
        theta = chain.basis[i](_nn_input(chain, i, xs, laws["z"], r))         # eq. (19)
        V, W = VW[i]
        F_hat, G_raw = ca.dot(V, theta), ca.dot(W, theta)
        G_hat = ca.if_else(G_raw > g_min[i], G_raw, g_min[i])                  # README, Deviations: floor
        bracket = -F_hat - K[i] * z
        if finite_time is not None:
            k_ft, gamma = finite_time
            bracket = bracket - k_ft[i] * sig_power(z, gamma)                  # finite-time option
        if coupling and i >= 1:
            bracket = bracket - laws["G_hat"][i - 1] * laws["z"][i - 1]
        command = bracket / G_hat                                              # eq. (11) / (17)
        for key, value in (("theta", theta), ("F_hat", F_hat), ("G_raw", G_raw), ("G_hat", G_hat)):
            laws[key].append(value)
        if i < chain.order - 1:
            laws["alpha"].append(command)
            z = xs[i + 1] - command                                            # eq. (7)
    laws["u"] = command
    return laws


def _chain_weight_updates(laws: dict, xs: list, VW: list, g_min, beta, xi, eta, projection: bool,
                          Ts=None) -> list:
    """Eq. (22) for every step of one chain (see :func:`_weight_update`): ``[V_1, W_1, ...]``
    rates (``Ts`` None) or forward-Euler next weights; the drive is ``x_{i+1}``, or ``u`` at the
    last step."""
    n = len(VW)
    out = []
    for i in range(n):
        drive = xs[i + 1] if i < n - 1 else laws["u"]
        out += _weight_update(laws["theta"][i], laws["z"][i], drive, *VW[i], laws["G_raw"][i],
                              g_min[i], beta[i], xi[i], eta[i], projection, Ts)
    return out


def _weight_update(theta, z, drive, V, W, G_raw, g_min, beta, xi, eta, projection: bool, Ts=None):
    """Eq. (22) (with the projection of the README's deviations list when ``projection``: when ``W^T Theta <= g_min`` and
    ``W_dot`` would lower it, its component along ``Theta`` is removed) for one step,
    factored so that every per-weight operation is a scaled sum of ``Theta`` and the weights:
    ``V_dot = (xi z) Theta - (xi eta) V``, ``W_dot = (beta drive z - s) Theta - (beta eta) W`` with
    the projection's step along ``Theta`` ``s = along / Theta.Theta`` when active, else 0, where
    ``along = W_dot_free . Theta = (beta drive z) Theta.Theta - (beta eta) W^T Theta`` is scalar
    (``G_raw = W^T Theta``). The same math as ``beta (Theta drive z - eta W)`` followed by
    ``W_dot - (W_dot.Theta / Theta.Theta) Theta``, up to rounding. ``Ts`` None: ``[V_dot, W_dot]``; else the forward-Euler
    ``[V + Ts V_dot, W + Ts W_dot]`` with ``Ts`` applied to the scalar factors. Scalars (floats
    or SX) ``g_min, beta, xi, eta``: :meth:`Controller.step` and :meth:`Controller._chain_step`
    both build their update here, so the operations and their order are the same (bit-identical)."""
    c_V, d_V = xi * z, xi * eta
    c_W, d_W = (beta * drive) * z, beta * eta
    if projection:
        tt = ca.dot(theta, theta)
        along = c_W * tt - d_W * G_raw
        active = ca.logic_and(ca.logic_and(G_raw <= g_min, along < 0), tt >= 1e-12)
        c_W = c_W - ca.if_else(active, along / ca.fmax(tt, 1e-12), 0.0)
    if Ts is None:
        return [c_V * theta - d_V * V, c_W * theta - d_W * W]
    # w + (Ts w_dot) with Ts inside the scalar factors. (Ts xi) z, not Ts (xi z): CasADi folds
    # constant * (constant * x), so this is the order the step (constant gains) and the chain
    # Function (gains as parameters) share. Not folded further into (1 - Ts d) W + (Ts c) Theta:
    # at the G^ floor the projection switches on W^T Theta <= g_min every sample, which
    # amplifies that rounding change to ~1e-8 in the 20 s closed loop (this form: ~1e-14)
    return [V + (((Ts * xi) * z) * theta - (Ts * d_V) * V), W + ((Ts * c_W) * theta - (Ts * d_W) * W)]

