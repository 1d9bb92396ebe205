"""Independent plain-numpy reference implementation (the test oracle of ``symbolic``).

Written from the equations alone (the paper's, read as the README's deviations list says): it imports neither CasADi nor ``symbolic``, and of the
``validation`` package only :mod:`nnbs.scenarios.schema` (pure data). Equation numbers are the
paper's. Everything here is deliberately direct (loops over chains and steps); the only
concessions to speed are precomputed ``1/(2 b^2)``, reusing ``Theta`` when two steps of a chain have
the same input and basis, and evaluating the reference/disturbance sinusoids once per time grid.

Weight-vector layout (README, Deviations): chains in order; within a chain steps ``i = 1..n``; within a step
first ``V_i`` then ``W_i``, each ``size = nodes + bias`` entries, the bias entry last.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

__all__ = [
    "deadzone",
    "deadzone_decomposition",
    "rbf",
    "RefBasis",
    "RefChain",
    "ReferenceController",
    "chains_from_scenario",
    "initial_weights",
    "quadrotor_f_g",
    "quadrotor_rhs",
    "references",
    "simulate_sampled",
]

#: Projection is skipped when ``Theta . Theta`` is below this (README, Deviations).
PROJECTION_EPS = 1e-12


# --------------------------------------------------------------------------------------------
# Dead-zone, eqs. (1) and (2)
# --------------------------------------------------------------------------------------------
def _check_deadzone(s_r: Any, s_l: Any, h_r: Any, h_l: Any) -> None:
    for name, v in (("s_r", s_r), ("s_l", s_l), ("h_r", h_r), ("h_l", h_l)):
        a = np.asarray(v, dtype=float)
        if not (np.all(np.isfinite(a)) and np.all(a > 0)):
            raise ValueError(f"dead-zone {name} = {v}: slopes and breakpoints must be positive "
                             f"magnitudes (README, Deviations)")


def deadzone(u: Any, s_r: Any, s_l: Any, h_r: Any, h_l: Any) -> np.ndarray:
    """Dead-zone output ``Uz(u)``, eq. (1) (README, Deviations), elementwise; parameters are positive
    magnitudes and broadcast against ``u``; NaN stays NaN, ``+-inf`` gives ``+-inf``."""
    _check_deadzone(s_r, s_l, h_r, h_l)
    u = np.asarray(u, dtype=float)
    s_r, s_l, h_r, h_l = (np.asarray(v, dtype=float) for v in (s_r, s_l, h_r, h_l))
    right = s_r * (u - h_r)
    left = s_l * (u + h_l)
    inside = np.where(np.isnan(u), np.nan, 0.0)
    return np.where(u >= h_r, right, np.where(u <= -h_l, left, inside))


def deadzone_decomposition(u: Any, s_r: Any, s_l: Any, h_r: Any,
                           h_l: Any) -> tuple[np.ndarray, np.ndarray]:
    """Decomposition ``Uz(u) = s(u) u + d(u)``, eq. (2): returns ``(s, d)`` with ``s = s_r`` for
    ``u > 0`` else ``s_l``; ``d = -s h_r`` (u >= h_r), ``-s u`` (inside), ``s h_l`` (u <= -h_l); both NaN at NaN."""
    _check_deadzone(s_r, s_l, h_r, h_l)
    u = np.asarray(u, dtype=float)
    s_r, s_l, h_r, h_l = (np.asarray(v, dtype=float) for v in (s_r, s_l, h_r, h_l))
    s = np.where(np.isnan(u), np.nan, np.where(u > 0, s_r, s_l))
    d = np.where(u >= h_r, -s * h_r, np.where(u <= -h_l, s * h_l, -s * u))
    return s, d


# --------------------------------------------------------------------------------------------
# RBF network, eqs. (6), (19)
# --------------------------------------------------------------------------------------------
def rbf(X: Any, centres: Any, widths: Any, bias: bool) -> np.ndarray:
    """Gaussian basis vector ``Theta(X)``, eq. (6) with the squared norm (README, Deviations):
    ``Theta_k = exp(-||X - c_k||^2 / (2 b_k^2))``, then a trailing 1 if ``bias``.

    ``X``: (dim,); ``centres``: (l, dim); ``widths``: scalar or (l,). Returns (l + bias,).
    """
    X = np.asarray(X, dtype=float).reshape(-1)
    c = np.atleast_2d(np.asarray(centres, dtype=float))
    if c.shape[1] != X.shape[0]:
        raise ValueError(f"rbf: X has {X.shape[0]} entries, centres have dim {c.shape[1]}")
    b = np.broadcast_to(np.asarray(widths, dtype=float), (c.shape[0],))
    sq = np.sum((X[None, :] - c) ** 2, axis=1)
    theta = np.exp(-sq / (2.0 * b * b))
    if bias:
        theta = np.append(theta, 1.0)
    return theta


@dataclass(frozen=True)
class RefBasis:
    """One step's Gaussian basis: ``centres`` (l, dim), ``widths`` (l,), ``bias``."""

    centres: np.ndarray
    widths: np.ndarray
    bias: bool = False

    @property
    def size(self) -> int:
        """Length of ``Theta`` (nodes plus the bias)."""
        return int(np.atleast_2d(self.centres).shape[0]) + int(self.bias)


@dataclass(frozen=True)
class RefChain:
    """One chain's controller design (same attribute names as ``symbolic``'s ChainController).
    ``finite_time``: None, or anything with ``gamma`` (0 < gamma < 1) and ``k`` (one per step)."""

    states: tuple[int, ...]
    K: tuple[float, ...]
    g_min: tuple[float, ...]
    beta: tuple[float, ...]
    xi: tuple[float, ...]
    eta: tuple[float, ...]
    basis: tuple[RefBasis, ...]
    inputs: str = "chain_states"
    include_reference: bool = False
    finite_time: Any = None


def _sig_power(z: float, gamma: float) -> float:
    """``sig(z)^gamma = sign(z) |z|^gamma`` (0 at z = 0; NaN stays NaN)."""
    return float(np.sign(z)) * abs(z) ** gamma


def _basis_size(basis: Any) -> int:
    return int(np.atleast_2d(np.asarray(basis.centres)).shape[0]) + int(bool(basis.bias))


# --------------------------------------------------------------------------------------------
# Controller, eqs. (7), (11), (17), (22)
# --------------------------------------------------------------------------------------------
class ReferenceController:
    """Adaptive RBFNN backstepping controller of README, Deviations for duck-typed chain specs.

    ``projection``: the G^ lower-bound projection of README, Deviations on every ``W_i'``; ``coupling``: add
    ``-G^_{i-1} z_{i-1}`` to the bracket of step ``i >= 2`` (README, Deviations, Deviation on (11)). A chain
    whose ``finite_time`` is set (``gamma``, ``k``) has ``-k_i sig(z_i)^gamma`` in the bracket of
    every step (after ``-K_i z_i``, before the coupling term).
    """

    def __init__(self, chains: Sequence[Any], *, projection: bool, coupling: bool) -> None:
        self.chains = list(chains)
        self.projection = bool(projection)
        self.coupling = bool(coupling)
        # offsets[j][i] = (start of V_i, start of W_i, size) in the weight vector
        self.offsets: list[list[tuple[int, int, int]]] = []
        pos = 0
        for chain in self.chains:
            n = len(chain.states)
            for name in ("K", "g_min", "beta", "xi", "eta", "basis"):
                if len(getattr(chain, name)) != n:
                    raise ValueError(f"chain.{name}: needs {n} entries (one per step)")
            if chain.inputs not in ("chain_states", "leading_states", "errors"):
                raise ValueError(f"chain.inputs = {chain.inputs!r}: unknown")
            steps = []
            for i, basis in enumerate(chain.basis):
                dim = _input_dim(chain.inputs, n, i, bool(chain.include_reference))
                got = np.atleast_2d(np.asarray(basis.centres)).shape[1]
                if got != dim:
                    raise ValueError(f"chain step {i + 1}: basis has dim {got}, but "
                                     f"inputs={chain.inputs!r} gives X of dim {dim}")
                size = _basis_size(basis)
                steps.append((pos, pos + size, size))
                pos += 2 * size
            self.offsets.append(steps)
        self.nw: int = pos
        # per chain, per step: (centres, 1 / (2 b^2), bias, K, g_min, beta, xi, eta, finite-time
        # (k_i, gamma) or None) as plain data
        self._steps = []
        # _reuse[j][i]: step i has the same X and basis as step i-1, so the same Theta (a speed-up only)
        self._reuse: list[list[bool]] = []
        for chain in self.chains:
            data = []
            reuse = []
            ft = getattr(chain, "finite_time", None)
            if ft is not None and not (0.0 < float(ft.gamma) < 1.0 and len(ft.k) == len(chain.states)):
                raise ValueError(f"chain.finite_time: gamma in (0, 1) and one k per step, got {ft}")
            for i, basis in enumerate(chain.basis):
                c = np.atleast_2d(np.asarray(basis.centres, dtype=float))
                b = np.broadcast_to(np.asarray(basis.widths, dtype=float), (c.shape[0],))
                inv2b2 = 1.0 / (2.0 * b * b)
                same = (i > 0 and chain.inputs == "chain_states" and bool(basis.bias) == data[-1][2]
                        and np.array_equal(c, data[-1][0]) and np.array_equal(inv2b2, data[-1][1]))
                reuse.append(bool(same))
                data.append((c, inv2b2, bool(basis.bias), float(chain.K[i]),
                             float(chain.g_min[i]), float(chain.beta[i]), float(chain.xi[i]),
                             float(chain.eta[i]),
                             None if ft is None else (float(ft.k[i]), float(ft.gamma))))
            self._steps.append(data)
            self._reuse.append(reuse)

    # -- one pass over all chains: control and adaptation together ----------------------------
    def _evaluate(self, x: Any, r: Any, w: Any) -> tuple[dict, np.ndarray]:
        x = np.asarray(x, dtype=float).reshape(-1)
        r = np.asarray(r, dtype=float).reshape(-1)
        w = np.asarray(w, dtype=float).reshape(-1)
        if w.shape[0] != self.nw:
            raise ValueError(f"weights: expected {self.nw} entries, got {w.shape[0]}")
        u_all: list[float] = []
        z_all: list[float] = []
        alpha_all: list[float] = []
        F_all: list[float] = []
        G_all: list[float] = []
        wdot = np.zeros(self.nw)

        for j, chain in enumerate(self.chains):
            n = len(chain.states)
            xs = [float(x[s]) for s in chain.states]
            rj = float(r[j])
            z: list[float] = []
            G_prev = 0.0
            target = rj  # what x_i tracks: r for i = 1, alpha_{i-1} afterwards
            for i in range(n):
                z.append(xs[i] - target)                                # (7) / z_{i+1}
                zi = z[i]
                if chain.inputs == "chain_states":
                    X = list(xs)
                elif chain.inputs == "leading_states":
                    X = xs[: i + 1]
                else:  # "errors"
                    X = list(z)
                if chain.include_reference:
                    X.append(rj)
                c, inv2b2, bias, K, g_min, beta, xi, eta, ft = self._steps[j][i]
                v0, w0, size = self.offsets[j][i]
                # Theta_i(X_i), eq. (6) (as rbf(), with 1/(2 b^2) precomputed); bias entry last
                if not self._reuse[j][i]:
                    theta = np.ones(size)
                    theta[: c.shape[0]] = np.exp(-((np.array(X) - c) ** 2).sum(axis=1) * inv2b2)
                    tt = float(theta @ theta)
                V = w[v0:v0 + size]
                W = w[w0:w0 + size]
                F_hat = float(V @ theta)
                G_raw = float(W @ theta)
                G_hat = max(G_raw, g_min)
                bracket = -F_hat - K * zi
                if ft is not None:
                    bracket -= ft[0] * _sig_power(zi, ft[1])            # finite-time option
                if self.coupling and i >= 1:
                    bracket -= G_prev * z[i - 1]
                out = bracket / G_hat                                   # (11) / (17)
                # adaptive laws (22)
                drive = xs[i + 1] if i < n - 1 else out                 # x_{i+1}, or u at i = n
                W_dot = theta * (beta * drive * zi) - (beta * eta) * W
                V_dot = theta * (xi * zi) - (xi * eta) * V
                if self.projection and G_raw <= g_min:
                    wt = float(W_dot @ theta)
                    if wt < 0 and tt >= PROJECTION_EPS:
                        W_dot = W_dot - (wt / tt) * theta
                wdot[v0:v0 + size] = V_dot
                wdot[w0:w0 + size] = W_dot

                z_all.append(zi)
                F_all.append(F_hat)
                G_all.append(G_hat)
                if i < n - 1:
                    alpha_all.append(out)
                    target = out
                else:
                    u_all.append(out)
                G_prev = G_hat

        diag = {
            "u": np.array(u_all),
            "z": np.array(z_all),
            "alpha": np.array(alpha_all),
            "F_hat": np.array(F_all),
            "G_hat": np.array(G_all),
        }
        return diag, wdot

    def control(self, x: Any, r: Any, w: Any) -> dict:
        """Commands ``u`` (17) and diagnostics ``z``, ``alpha`` (11), ``F_hat``, ``G_hat`` (floored)."""
        return self._evaluate(x, r, w)[0]

    def adaptation(self, x: Any, r: Any, w: Any) -> np.ndarray:
        """Weight derivative ``w'`` of the adaptive laws (22), with projection if enabled."""
        return self._evaluate(x, r, w)[1]

    def step(self, x: Any, r: Any, w: Any, Ts: float) -> tuple[np.ndarray, np.ndarray]:
        """Sampled-data step (README, Deviations): ``u`` from the current weights, ``w + Ts * w'``."""
        diag, wdot = self._evaluate(x, r, w)
        return diag["u"], np.asarray(w, dtype=float).reshape(-1) + Ts * wdot


# --------------------------------------------------------------------------------------------
# From a scenario (README, Deviations)
# --------------------------------------------------------------------------------------------
def _input_dim(inputs: str, n: int, i: int, include_reference: bool) -> int:
    base = n if inputs == "chain_states" else i + 1
    return base + int(include_reference)


def _centres(net: Any, dim: int) -> np.ndarray:
    kind = net.centres
    if kind == "diagonal":
        lo, hi = net.range
        v = np.linspace(float(lo), float(hi), int(net.nodes))
        return np.repeat(v[:, None], dim, axis=1)
    if kind == "grid":
        lo, hi = net.range
        v = np.linspace(float(lo), float(hi), int(net.nodes))
        return np.array(list(itertools.product(v, repeat=dim)), dtype=float)
    if kind == "explicit":
        c = np.atleast_2d(np.asarray(net.points, dtype=float))
        if c.shape[1] != dim:
            raise ValueError(f"explicit centres have dim {c.shape[1]}, NN input has dim {dim}")
        return c
    raise ValueError(f"network.centres = {kind!r}: unknown")


def chains_from_scenario(sc: Any) -> list[RefChain]:
    """Build the four quadrotor chains (states ``(2j, 2j+1)``) from the scenario's numbers."""
    net = sc.network
    chains = []
    for j, ch in enumerate(sc.channels):
        n = 2  # every quadrotor chain: (x_{2j}, x_{2j+1})
        if len(ch.K) != n:
            raise ValueError(f"channel {j}: quadrotor chains have order 2, got {len(ch.K)} gains")
        bases = []
        for i in range(n):
            dim = _input_dim(net.inputs, n, i, bool(net.include_reference))
            c = _centres(net, dim)
            width = np.asarray(net.width, dtype=float).reshape(-1)
            b = np.broadcast_to(width, (c.shape[0],)).copy()
            bases.append(RefBasis(centres=c, widths=b, bias=bool(net.bias)))
        chains.append(RefChain(
            states=(2 * j, 2 * j + 1),
            K=tuple(float(v) for v in ch.K),
            g_min=tuple(float(v) for v in ch.g_min),
            beta=tuple(float(v) for v in ch.beta),
            xi=tuple(float(v) for v in ch.xi),
            eta=tuple(float(v) for v in ch.eta),
            basis=tuple(bases),
            inputs=net.inputs,
            include_reference=bool(net.include_reference),
            finite_time=getattr(ch, "finite_time", None),
        ))
    return chains


def initial_weights(sc: Any) -> np.ndarray:
    """Initial weights (README, Deviations): zeros, except the bias entries ``V_i,bias = v0_bias[i]`` and
    ``W_i,bias = w0_bias[i]`` when the basis has a bias."""
    chains = chains_from_scenario(sc)
    ctrl = ReferenceController(chains, projection=False, coupling=False)
    w = np.zeros(ctrl.nw)
    for j, ch in enumerate(sc.channels):
        for i, (v0, w0, size) in enumerate(ctrl.offsets[j]):
            if chains[j].basis[i].bias:
                w[v0 + size - 1] = float(ch.v0_bias[i])
                w[w0 + size - 1] = float(ch.w0_bias[i])
    return w


def _deadzone_params(dz: Any) -> tuple[float, float, float, float]:
    if hasattr(dz, "s_r"):
        params = float(dz.s_r), float(dz.s_l), float(dz.h_r), float(dz.h_l)
    else:
        params = tuple(float(v) for v in dz)
    _check_deadzone(*params)
    return params  # type: ignore[return-value]


def _deadzone_scalar(u: float, s_r: float, s_l: float, h_r: float, h_l: float) -> float:
    """Eq. (1) for one float (same as :func:`deadzone`, without the array overhead)."""
    if u >= h_r:
        return s_r * (u - h_r)
    if u <= -h_l:
        return s_l * (u + h_l)
    if u != u:  # NaN propagates
        return u
    return 0.0


# --------------------------------------------------------------------------------------------
# Quadrotor, eqs. (31)-(34) (README, Deviations)
# --------------------------------------------------------------------------------------------
def quadrotor_f_g(x: Any, p: Any) -> tuple[np.ndarray, np.ndarray]:
    """``f_j``, ``g_j`` of the second equation of each chain (README, Deviations, with its sign deviations).
    ``x`` = [z, z', phi, phi', theta, theta', psi, psi'] (paper x1..x8)."""
    x1, x2, x3, x4, x5, x6, x7, x8 = np.asarray(x, dtype=float).reshape(-1).tolist()
    a1 = -p.Kaz / p.m
    a2 = -p.Kax3 / p.Ix
    a3 = (p.Iy - p.Iz) / p.Ix
    a4 = -p.Jr * p.Omega_r / p.Ix
    a5 = -p.Kax5 / p.Iy
    a6 = (p.Iz - p.Ix) / p.Iy
    a7 = p.Jr * p.Omega_r / p.Iy
    a8 = -p.Kax7 / p.Iz
    a9 = (p.Ix - p.Iy) / p.Iz
    f = np.array([
        a1 * x2 - p.g,
        a2 * x4 ** 2 + a3 * x8 * x6 + a4 * x6,
        a5 * x6 ** 2 + a6 * x8 * x4 + a7 * x6,
        a8 * x8 ** 2 + a9 * x4 * x6,
    ])
    g = np.array([
        math.cos(x3) * math.cos(x5) / p.m,
        1.0 / p.Ix,
        1.0 / p.Iy,
        1.0 / p.Iz,
    ])
    return f, g


def quadrotor_rhs(x: Any, Uz: Any, t: float, sc: Any) -> np.ndarray:
    """Plant right-hand side (31)-(34): ``x_{2j}' = x_{2j+1}``,
    ``x_{2j+1}' = f_j + g_j Uz_j + delta_j(t)``."""
    delta = [float(sc.channels[j].disturbance(t)) for j in range(4)]
    return _rhs(x, Uz, delta, sc.plant)


def _rhs(x: Any, Uz: Any, delta: Sequence[float], p: Any) -> np.ndarray:
    """:func:`quadrotor_rhs` with the disturbances ``delta_j`` already evaluated."""
    x = np.asarray(x, dtype=float).reshape(-1)
    f, g = quadrotor_f_g(x, p)
    dx = np.empty(8)
    for j in range(4):
        dx[2 * j] = x[2 * j + 1]
        dx[2 * j + 1] = f[j] + g[j] * float(Uz[j]) + delta[j]
    return dx


def _on_grid(fun: Any, t: np.ndarray) -> np.ndarray:
    """``fun`` at every time in ``t``: one vectorised call if ``fun`` accepts arrays."""
    try:
        v = np.asarray(fun(t), dtype=float)
        if v.shape == t.shape:
            return v
    except TypeError:
        pass
    return np.array([float(fun(tt)) for tt in t])


def references(sc: Any, t: float) -> np.ndarray:
    """References ``r(t) = [z_d, phi_d, theta_d, psi_d]`` (README, Deviations)."""
    return np.array([float(ch.reference(t)) for ch in sc.channels])


def simulate_sampled(sc: Any, *, Ts: float | None = None) -> dict:
    """Sampled-data closed loop (README, Deviations): controller at ``t_k = k Ts`` with zero-order hold,
    forward-Euler weight update, plant by one classical RK4 step per sample.

    Returns ``t`` (N+1,), ``x`` (N+1, 8), ``u`` (N, 4), ``Uz`` (N, 4), final ``w`` and
    ``diverged_at`` (time of the first non-finite or out-of-bound state, else None); on
    divergence the arrays end with that state.
    """
    sim = sc.simulation
    Ts = float(sim.Ts if Ts is None else Ts)
    N = int(round(float(sim.T) / Ts))
    bound = float(sim.divergence_bound)
    ctrl = ReferenceController(chains_from_scenario(sc), projection=bool(sc.projection),
                               coupling=bool(sc.coupling))
    dz = [_deadzone_params(ch.deadzone) for ch in sc.channels]
    w = initial_weights(sc)

    t = np.arange(N + 1) * Ts
    X = np.full((N + 1, 8), np.nan)
    U = np.full((N, 4), np.nan)
    UZ = np.full((N, 4), np.nan)
    X[0] = np.asarray(sim.x0, dtype=float).reshape(8)
    diverged_at = None
    last = N  # index of the last state computed

    def bad(xv: np.ndarray) -> bool:
        return not np.all(np.isfinite(xv)) or bool(np.any(np.abs(xv) > bound))

    # references at t_k, disturbances at t_k and t_k + Ts/2 (the RK4 stage times)
    R = np.stack([_on_grid(ch.reference, t) for ch in sc.channels], axis=1)
    D = np.stack([_on_grid(ch.disturbance, t) for ch in sc.channels], axis=1)
    D_half = np.stack([_on_grid(ch.disturbance, t[:-1] + 0.5 * Ts) for ch in sc.channels], axis=1)
    p = sc.plant

    if bad(X[0]):
        diverged_at, last = 0.0, 0
    else:
        for k in range(N):
            xk = X[k]
            u, w = ctrl.step(xk, R[k], w, Ts)
            uz = [_deadzone_scalar(float(u[j]), *dz[j]) for j in range(4)]
            U[k] = u
            UZ[k] = uz
            # classical RK4 over [t_k, t_k + Ts] with Uz held (= quadrotor_rhs at t_k, t_k + Ts/2, ...)
            k1 = _rhs(xk, uz, D[k], p)
            k2 = _rhs(xk + 0.5 * Ts * k1, uz, D_half[k], p)
            k3 = _rhs(xk + 0.5 * Ts * k2, uz, D_half[k], p)
            k4 = _rhs(xk + Ts * k3, uz, D[k + 1], p)
            X[k + 1] = xk + (Ts / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if bad(X[k + 1]):
                diverged_at, last = float(t[k + 1]), k + 1
                break
    return {
        "t": t[: last + 1],
        "x": X[: last + 1],
        "u": U[:last],
        "Uz": UZ[:last],
        "w": w,
        "diverged_at": diverged_at,
    }
