"""The quadrotor (31)-(34) (README, Deviations) and its sampled-data closed loop in plain numpy:
the oracle's own plant, the plain numbers of a quadrotor loop read off a Problem
(:func:`quadrotor_loop`: the controller design from the problem's scenario origin, as plain data,
the centres generated here; the runtime values from the problem itself) and the loop
(:func:`simulate_sampled`).

Nothing here imports CasADi or ``nnbs.symbolic`` (of nnbs only the pure-data
:class:`nnbs.scenarios.tables.Sinusoid`): a Problem is read duck-typed (``origin.scenario``,
``parameters``, ``x0``, ``w0``, ``T``, ``Ts``, ``divergence_bound``), as plain numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Mapping, Sequence

import numpy as np

from nnbs.scenarios.tables import Sinusoid

from .controller import RefChain, RefFiniteTime, ReferenceController, input_dim
from .deadzone import check_deadzone, deadzone_scalar
from .rbf import RefBasis, centres

__all__ = ["QUADROTOR_KEYS", "RefChannel", "QuadrotorLoop", "chains_from_design",
           "initial_weights", "quadrotor_loop", "quadrotor_f_g", "quadrotor_rhs", "simulate_sampled"]

#: The quadrotor's ``[plant]`` keys (runtime parameters ``plant.<key>`` of its problems).
QUADROTOR_KEYS = ("m", "g", "Ix", "Iy", "Iz", "Jr", "Omega_r", "Kaz", "Kax3", "Kax5", "Kax7")
_SINUSOID = ("offset", "sin", "cos")
_DEADZONE = ("s_r", "s_l", "h_r", "h_l")


@dataclass(frozen=True)
class RefChannel:
    """One chain's signals.

    Parameters
    ----------
    name : str
        The channel.
    reference : Sinusoid
        The reference of its output (m or rad).
    disturbance : Sinusoid
        The disturbance on its last equation (m/s^2 or rad/s^2).
    deadzone : (float, float, float, float)
        ``(s_r, s_l, h_r, h_l)``, magnitudes > 0.
    """

    name: str
    reference: Sinusoid
    disturbance: Sinusoid
    deadzone: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        check_deadzone(*self.deadzone)


@dataclass(frozen=True)
class QuadrotorLoop:
    """The plain numbers of a quadrotor closed loop (:func:`quadrotor_loop`).

    Parameters
    ----------
    plant : object
        The quadrotor's numbers as attributes (:data:`QUADROTOR_KEYS`: kg, m/s^2, kg m^2, ...).
    channels : tuple of RefChannel
        (4,).
    chains : tuple of RefChain
        (4,), the controller design.
    projection, coupling : bool
        The controller's switches.
    x0 : numpy.ndarray
        Initial state (8,).
    w0 : numpy.ndarray
        Initial weights (nw,).
    Ts, T : float
        Sample time and horizon, s.
    divergence_bound : float
        A run diverges when some ``|x_i|`` exceeds it.
    """

    plant: Any
    channels: tuple[RefChannel, ...]
    chains: tuple[RefChain, ...]
    projection: bool
    coupling: bool
    x0: np.ndarray
    w0: np.ndarray
    Ts: float
    T: float
    divergence_bound: float

    def controller(self) -> ReferenceController:
        """The numpy controller of this loop's design.

        Returns
        -------
        ReferenceController
        """
        return ReferenceController(self.chains, projection=self.projection, coupling=self.coupling)

    def references(self, t: float) -> np.ndarray:
        """References ``r(t) = [z_d, phi_d, theta_d, psi_d]``.

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        numpy.ndarray
            (4,), m and rad.
        """
        return np.array([float(ch.reference(t)) for ch in self.channels])


def _finite_time(value: Mapping | None) -> RefFiniteTime | None:
    return None if value is None else RefFiniteTime(float(value["gamma"]), tuple(float(k) for k in value["k"]))


def chains_from_design(scenario: Mapping) -> list[RefChain]:
    """The four quadrotor chains (states ``(2j, 2j+1)``) of a scenario's plain data (the TOML
    layout: its ``network`` and ``channel`` tables), the centres generated here.

    Parameters
    ----------
    scenario : mapping
        The scenario as plain data (e.g. ``problem.origin.scenario``).

    Returns
    -------
    list of RefChain
        One per channel.
    """
    net = scenario["network"]
    include_reference = bool(net.get("include_reference", False))
    chains = []
    for j, ch in enumerate(scenario["channel"]):
        n = 2  # every quadrotor chain: (x_{2j}, x_{2j+1})
        if len(ch["K"]) != n:
            raise ValueError(f"channel {j}: quadrotor chains have order 2, got {len(ch['K'])} gains")
        bases = []
        for i in range(n):
            c = centres(net, input_dim(net["inputs"], n, i, include_reference))
            width = np.asarray(net["width"], dtype=float).reshape(-1)
            bases.append(RefBasis(centres=c, widths=np.broadcast_to(width, (c.shape[0],)).copy(),
                                  bias=bool(net["bias"])))
        chains.append(RefChain(
            states=(2 * j, 2 * j + 1), basis=tuple(bases), inputs=net["inputs"],
            include_reference=include_reference, finite_time=_finite_time(ch.get("finite_time")),
            **{k: tuple(float(v) for v in ch[k]) for k in ("K", "g_min", "beta", "xi", "eta")}))
    return chains


def initial_weights(scenario: Mapping) -> np.ndarray:
    """Initial weights of a scenario's plain data (README, Deviations): zeros, except the bias
    entries ``V_i,bias = v0_bias[i]`` and ``W_i,bias = w0_bias[i]`` when the basis has a bias.

    Parameters
    ----------
    scenario : mapping
        The scenario as plain data.

    Returns
    -------
    numpy.ndarray
        (nw,) in the layout of :class:`~nnbs.oracle.controller.ReferenceController`.
    """
    chains = chains_from_design(scenario)
    ctrl = ReferenceController(chains, projection=False, coupling=False)
    w = np.zeros(ctrl.nw)
    for j, ch in enumerate(scenario["channel"]):
        for i, (v0, w0, size) in enumerate(ctrl.offsets[j]):
            if chains[j].basis[i].bias:
                w[v0 + size - 1] = float(ch.get("v0_bias", [0.0] * 2)[i])
                w[w0 + size - 1] = float(ch.get("w0_bias", [0.0] * 2)[i])
    return w


def quadrotor_loop(problem: Any) -> QuadrotorLoop:
    """The plain numbers of a quadrotor problem made from a scenario (read duck-typed).

    Parameters
    ----------
    problem : nnbs.problem.Problem
        Its ``origin.scenario`` gives the controller design, the plant model (must be
        "quadrotor") and the sinusoids' ``omega``; its ``parameters`` (``plant.<key>``,
        ``channel.<c>.deadzone.<key>``, ``channel.<c>.reference.<key>``, ...) the plant, the
        dead-zones and the sinusoids' coefficients; ``x0``, ``w0``, ``Ts``, ``T``,
        ``divergence_bound`` the rest.

    Returns
    -------
    QuadrotorLoop
        Raises ``ValueError`` for a problem without a scenario origin or another plant model.
    """
    if problem.origin is None:
        raise ValueError(f"quadrotor_loop: problem {problem.name!r} has no scenario origin; the "
                         "oracle reads its design off a problem made from a scenario")
    sc, p = problem.origin.scenario, problem.parameters
    if sc["plant"]["model"] != "quadrotor":
        raise ValueError(f"quadrotor_loop: plant model {sc['plant']['model']!r}; the oracle has the "
                         "quadrotor only")

    def sinusoid(name: str, table: str, ch: Mapping) -> Sinusoid:
        return Sinusoid(*(p[f"channel.{name}.{table}.{k}"] for k in _SINUSOID),
                           omega=float(ch[table].get("omega", 0.0)))
    channels = tuple(RefChannel(ch["name"], sinusoid(ch["name"], "reference", ch),
                                sinusoid(ch["name"], "disturbance", ch),
                                tuple(p[f"channel.{ch['name']}.deadzone.{k}"] for k in _DEADZONE))
                     for ch in sc["channel"])
    plant = SimpleNamespace(**{k: p[f"plant.{k}"] for k in QUADROTOR_KEYS})
    return QuadrotorLoop(plant, channels, tuple(chains_from_design(sc)), bool(sc["controller"]["projection"]),
                         bool(sc["controller"]["coupling"]), np.array(problem.x0, dtype=float),
                         np.array(problem.w0, dtype=float), float(problem.Ts), float(problem.T),
                         float(problem.divergence_bound))


def quadrotor_f_g(x: Any, p: Any) -> tuple[np.ndarray, np.ndarray]:
    """``f_j``, ``g_j`` of the second equation of each chain (README, Deviations, with its sign
    deviations).

    Parameters
    ----------
    x : array_like
        State (8,): [z, z', phi, phi', theta, theta', psi, psi'] (paper x1..x8).
    p : object
        The plant's numbers as attributes (:data:`QUADROTOR_KEYS`).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``f`` (4,) and ``g`` (4,).
    """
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


def quadrotor_rhs(x: Any, Uz: Any, t: float, loop: Any) -> np.ndarray:
    """Plant right-hand side (31)-(34): ``x_{2j}' = x_{2j+1}``,
    ``x_{2j+1}' = f_j + g_j Uz_j + delta_j(t)``.

    Parameters
    ----------
    x : array_like
        State (8,).
    Uz : array_like
        Dead-zone outputs (4,), N and N m.
    t : float
        Time, s.
    loop : object
        Its ``plant`` numbers and its ``channels``' disturbances (a :class:`QuadrotorLoop`).

    Returns
    -------
    numpy.ndarray
        ``x'`` (8,).
    """
    delta = [float(loop.channels[j].disturbance(t)) for j in range(4)]
    return _rhs(x, Uz, delta, loop.plant)


def _rhs(x: Any, Uz: Any, delta: Sequence[float], p: Any) -> np.ndarray:
    """:func:`quadrotor_rhs` with the disturbances ``delta_j`` already evaluated."""
    x = np.asarray(x, dtype=float).reshape(-1)
    f, g = quadrotor_f_g(x, p)
    dx = np.empty(8)
    for j in range(4):
        dx[2 * j] = x[2 * j + 1]
        dx[2 * j + 1] = f[j] + g[j] * float(Uz[j]) + delta[j]
    return dx


def simulate_sampled(loop: QuadrotorLoop, *, Ts: float | None = None) -> dict:
    """Sampled-data closed loop (README, Deviations): controller at ``t_k = k Ts`` with zero-order
    hold, forward-Euler weight update, plant by one classical RK4 step per sample.

    Parameters
    ----------
    loop : QuadrotorLoop
        The numbers of the loop (:func:`quadrotor_loop`).
    Ts : float, optional
        Sample time, s (default ``loop.Ts``).

    Returns
    -------
    dict
        ``t`` (N+1,), ``x`` (N+1, 8), ``u`` (N, 4), ``Uz`` (N, 4), final ``w`` and
        ``diverged_at`` (time of the first non-finite or out-of-bound state, else None); on
        divergence the arrays end with that state.
    """
    Ts = float(loop.Ts if Ts is None else Ts)
    N = int(round(loop.T / Ts))
    bound = loop.divergence_bound
    ctrl = loop.controller()
    dz = [ch.deadzone for ch in loop.channels]
    w = np.array(loop.w0, dtype=float)

    t = np.arange(N + 1) * Ts
    X = np.full((N + 1, 8), np.nan)
    U = np.full((N, 4), np.nan)
    UZ = np.full((N, 4), np.nan)
    X[0] = np.asarray(loop.x0, dtype=float).reshape(8)
    diverged_at = None
    last = N  # index of the last state computed

    def bad(xv: np.ndarray) -> bool:
        return not np.all(np.isfinite(xv)) or bool(np.any(np.abs(xv) > bound))

    # references at t_k, disturbances at t_k and t_k + Ts/2 (the RK4 stage times)
    R = np.stack([ch.reference(t) for ch in loop.channels], axis=1)
    D = np.stack([ch.disturbance(t) for ch in loop.channels], axis=1)
    D_half = np.stack([ch.disturbance(t[:-1] + 0.5 * Ts) for ch in loop.channels], axis=1)
    p = loop.plant

    if bad(X[0]):
        diverged_at, last = 0.0, 0
    else:
        for k in range(N):
            xk = X[k]
            u, w = ctrl.step(xk, R[k], w, Ts)
            uz = [deadzone_scalar(float(u[j]), *dz[j]) for j in range(4)]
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
