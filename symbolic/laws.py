"""The control laws of one chain as SX expressions: the errors (7), the basis values (19), the
estimates F^ and G^ (floored: README, Deviations), the virtual controls (11) and the command (17),
with the optional finite-time term (:mod:`nnbs.symbolic.finite_time`)."""
from __future__ import annotations

import casadi as ca

from .finite_time import sig_power

__all__ = ["nn_input", "chain_laws"]


def nn_input(chain, i: int, xs: list, zs: list, r):
    """The NN input ``X_i`` of 0-based step ``i`` (README, Deviations: the paper leaves it open).

    Parameters
    ----------
    chain : ChainController
        Its ``inputs`` and ``include_reference`` choose the entries.
    i : int
        Step, 0-based.
    xs, zs : list of SX
        The chain's states and the errors ``z_1..z_{i+1}`` so far.
    r : SX
        The chain's reference.

    Returns
    -------
    SX
        Column ``X_i``.
    """
    if chain.inputs == "chain_states":
        parts = list(xs)
    elif chain.inputs == "leading_states":
        parts = xs[: i + 1]
    else:
        parts = zs[: i + 1]
    if chain.include_reference:
        parts = parts + [r]
    return ca.vertcat(*parts)


def chain_laws(chain, xs: list, r, VW: list, K, g_min, coupling: bool, finite_time=None) -> dict:
    """Eqs. (7), (11), (17) for one chain.

    Parameters
    ----------
    chain : ChainController
        The chain's design (order, bases, NN inputs).
    xs : list of SX
        Its states ``x_{j,1..n}``.
    r : SX
        Its reference.
    VW : list of (SX, SX)
        The weights ``(V_i, W_i)`` per step.
    K, g_min : sequence
        Gain and G^ floor per step (numbers or SX).
    coupling : bool
        Add the backstepping cross term ``-G^_{i-1} z_{i-1}`` in step ``i >= 2``.
    finite_time : (sequence, float or SX), optional
        ``(k per step, gamma)``: the term ``-k_i sig(z_i)^gamma`` in the bracket, after
        ``-K_i z_i`` and before the coupling term; None: the paper's laws.

    Returns
    -------
    dict
        Per step ``z``, ``theta``, ``F_hat``, ``G_raw`` (``W^T Theta``), ``G_hat`` (floored),
        ``alpha`` (steps 1..n-1), and the command ``u``.
    """
    laws = {k: [] for k in ("z", "theta", "F_hat", "G_raw", "G_hat", "alpha")}
    z = xs[0] - r                                                              # eq. (7)
    for i in range(chain.order):
        laws["z"].append(z)
        theta = chain.basis[i](nn_input(chain, i, xs, laws["z"], r))          # eq. (19)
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
