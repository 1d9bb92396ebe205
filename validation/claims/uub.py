"""Theorem 4 (UUB) against a run: ideal weights by least squares, psi1 and psi2 of (27)-(28), the
bound they give on the errors, and the algebra of (29)-(30).

For one chain of the quadrotor (steps i = 1, 2) with the simulated plant known:

* the functions the networks stand in for (Remark 1, (15)): ``F_1 = -r'`` and ``G_1 = 1``
  (``x_1' = x_2`` exactly), ``F_2 = f(x) + delta(t) + g(x) d(u) - alpha_1'`` and
  ``G_2* = g(x) s(u)`` with the dead-zone decomposition (2); ``r'`` and ``alpha_1' =
  d(x_2 - z_2)/dt`` by finite differences along the run;
* ideal weights ``V_i*, W_i*`` by (ridge) least squares of those samples on ``Theta_i(X(t))``
  (the visited region only; the ridge parameter that gives the smallest psi2), residuals ``mu_f, mu_g`` and ``theta_i = mu_f + mu_g x_{i+1}``
  (``mu_f + mu_g u`` at i = 2), (21);
* ``psi1 = min_i {K_i - 1/2, eta_i beta_i, eta_i xi_i}`` and ``psi2 = sum_i (max_t theta_i^2 / 2 +
  eta_i |W_i*|^2 / 2 + eta_i |V_i*|^2 / 2)``, (27)-(28);
* from ``L' <= -psi1 L + psi2``: ``L(t) <= (L(0) - psi2/psi1) e^(-psi1 t) + psi2/psi1``, so
  ``|z(t)| <= sqrt(2 L_bound(t))``, ultimately ``sqrt(2 psi2/psi1)``.

Only the numpy oracle's plant and dead-zone are used (no CasADi), with the numbers it reads off
the run's problem (:func:`nnbs.oracle.quadrotor_loop`).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from nnbs.oracle import ReferenceController, deadzone_decomposition, quadrotor_f_g, quadrotor_loop

__all__ = ["LyapunovAlgebra", "ChainBound", "lyapunov_algebra", "chain_bound"]


@dataclass(frozen=True)
class LyapunovAlgebra:
    """(29)-(30) for given ``L0``, ``psi1``, ``psi2``: the solution of the comparison equation
    ``L' = -psi1 L + psi2`` is bounded by ``max(L0, psi2/psi1)`` and tends to ``psi2/psi1``;
    the paper prints the bound ``L0 - psi2/psi1``.

    Parameters
    ----------
    L0 : float
        ``L(0)``.
    psi1, psi2 : float
        The constants of (27)-(28), 1/s.
    ultimate : float
        ``psi2 / psi1``.
    sup_bound : float
        ``max(L0, psi2/psi1)``.
    printed_bound : float
        ``L0 - psi2/psi1``.
    printed_holds : bool
        The printed bound is above the solution at every time (false whenever ``psi2 > 0``,
        at ``t = 0`` already).
    printed_radius : float or None
        ``sqrt(2 (L0 - psi2/psi1))`` of (30), None when negative.
    """

    L0: float
    psi1: float
    psi2: float
    ultimate: float
    sup_bound: float
    printed_bound: float
    printed_holds: bool
    printed_radius: float | None

    def bound(self, t) -> np.ndarray:
        """``(L0 - psi2/psi1) e^(-psi1 t) + psi2/psi1``.

        Parameters
        ----------
        t : array_like
            Times, s.

        Returns
        -------
        numpy.ndarray
            The bound, same shape as ``t``.
        """
        t = np.asarray(t, dtype=float)
        return (self.L0 - self.ultimate) * np.exp(-self.psi1 * t) + self.ultimate

    def to_dict(self) -> dict:
        """The algebra as plain data."""
        return asdict(self)


def lyapunov_algebra(L0: float, psi1: float, psi2: float) -> LyapunovAlgebra:
    """The check of (29)-(30) described in :class:`LyapunovAlgebra`.

    Parameters
    ----------
    L0 : float
        ``L(0)``.
    psi1 : float
        1/s, > 0.
    psi2 : float
        1/s.

    Returns
    -------
    LyapunovAlgebra
    """
    if not psi1 > 0:
        raise ValueError(f"lyapunov_algebra: psi1 = {psi1}: must be > 0")
    ultimate = psi2 / psi1
    printed = L0 - ultimate
    return LyapunovAlgebra(float(L0), float(psi1), float(psi2), float(ultimate), float(max(L0, ultimate)),
                           float(printed), bool(printed >= max(L0, ultimate)),
                           float(np.sqrt(2 * printed)) if printed >= 0 else None)


@dataclass(frozen=True)
class ChainBound:
    """Theorem 4 for one chain along one run (see the module docstring).

    Parameters
    ----------
    channel : str
        The chain.
    psi1, psi2 : float
        (27)-(28), 1/s.
    L0 : float
        ``L(0)`` of (23).
    measured : float
        Max of ``|(z_1, z_2)|`` over the second half of the run (channel units).
    bound_half : float
        The largest ``sqrt(2 L_bound(t))`` over that window.
    ultimate_bound : float
        ``sqrt(2 psi2/psi1)``.
    holds : bool
        ``measured <= bound_half``.
    ratio : float
        ``bound_half / measured``.
    fit_residual : tuple of float
        RMS of ``mu_f`` per step relative to the RMS of ``F`` (how well the basis represents
        ``F`` on the visited set).
    psi2_lstsq : float
        psi2 with plain least-squares ideal weights (for comparison), 1/s.
    algebra : LyapunovAlgebra
        (29)-(30) with these numbers.
    """

    channel: str
    psi1: float
    psi2: float
    L0: float
    measured: float
    bound_half: float
    ultimate_bound: float
    holds: bool
    ratio: float
    fit_residual: tuple[float, ...]
    psi2_lstsq: float
    algebra: LyapunovAlgebra

    def to_dict(self) -> dict:
        """The bound as plain data."""
        return asdict(self)


#: Ridge parameters tried for the ideal weights (relative to the mean of diag(Theta^T Theta)).
RIDGE = tuple(10.0 ** k for k in range(-10, 5, 2))


def _ridge(theta: np.ndarray, y: np.ndarray) -> list[np.ndarray]:
    """Ridge least-squares solutions of ``theta w = y``, one per :data:`RIDGE` value."""
    A, b = theta.T @ theta, theta.T @ y
    scale = float(np.mean(np.diag(A)))
    return [np.linalg.solve(A + lam * scale * np.eye(len(A)), b) for lam in RIDGE]


def _psi2_term(theta, F, G, drive, eta, V, W) -> float:
    """One step's share of psi2 (28) with ideal weights ``V``, ``W``."""
    vartheta = (F - theta @ V) + (G - theta @ W) * drive                         # (21)
    return float(np.max(vartheta ** 2) / 2 + eta * (V @ V + W @ W) / 2)


def _ideal_weights(theta, F, G, drive, eta) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Ideal weights ``(V*, W*)`` of one step: among ridge fits of ``F`` and ``G`` on ``theta``
    (the Gaussian basis is nearly collinear, so plain least squares gives huge weights), the pair
    with the smallest contribution to psi2, ``max_t theta_i^2 / 2 + eta (|V|^2 + |W|^2) / 2``
    (any weights qualify as ideal in Assumption 1: the proof's bound is best with these). Returns
    ``(that contribution, V*, W*, mu_f)``."""
    fits_V, fits_W = _ridge(theta, F), _ridge(theta, G)
    best = None
    for V in fits_V:
        for W in fits_W:
            term = _psi2_term(theta, F, G, drive, eta, V, W)
            if best is None or term < best[0]:
                best = (term, V, W, F - theta @ V)
    return best


def _basis_matrix(X: np.ndarray, basis) -> np.ndarray:
    """``Theta(X_k)`` for every row of ``X`` (K, dim): (K, size), eq. (6) with the squared norm."""
    c = np.atleast_2d(basis.centres)
    b = np.broadcast_to(np.asarray(basis.widths, dtype=float), (c.shape[0],))
    theta = np.exp(-((X[:, None, :] - c[None]) ** 2).sum(axis=2) / (2.0 * b * b))
    return np.hstack([theta, np.ones((len(X), 1))]) if basis.bias else theta


def chain_bound(result, j: int) -> ChainBound:
    """Theorem 4 for one chain of a finished quadrotor run.

    Parameters
    ----------
    result : SimulationResult
        A finished run of a problem made from a scenario (order-2 chains, NN input
        ``chain_states``); the plant and design numbers are read off its problem by the oracle.
    j : int
        The chain.

    Returns
    -------
    ChainBound
    """
    loop = quadrotor_loop(result.problem)
    ch, chain = loop.channels[j], loop.chains[j]
    if len(chain.states) != 2 or chain.inputs != "chain_states":
        raise ValueError("chain_bound: needs an order-2 chain with inputs = 'chain_states'")
    t, x, u = result.t, result.x, result.u[:, j]
    x1, x2 = x[:, 2 * j], x[:, 2 * j + 1]
    z = result.z[:, 2 * j:2 * j + 2]
    r = result.r[:, j]
    f, g = np.array([[v[j] for v in quadrotor_f_g(xk, loop.plant)] for xk in x]).T
    s, d = deadzone_decomposition(u, *ch.deadzone)
    alpha = x2 - z[:, 1]
    F = [-np.gradient(r, t), f + ch.disturbance(t) + g * d - np.gradient(alpha, t)]
    G = [np.ones_like(t), g * s]
    drive = [x2, u]
    X = np.stack([x1, x2], axis=1)
    psi2, psi2_lstsq, residual, V_star, W_star = 0.0, 0.0, [], [], []
    for i in range(2):
        theta = _basis_matrix(X, chain.basis[i])
        term, V, W, mu_f = _ideal_weights(theta, F[i], G[i], drive[i], chain.eta[i])
        psi2 += term
        lstsq = [np.linalg.lstsq(theta, y, rcond=None)[0] for y in (F[i], G[i])]
        psi2_lstsq += _psi2_term(theta, F[i], G[i], drive[i], chain.eta[i], *lstsq)
        residual.append(float(np.sqrt(np.mean(mu_f ** 2)) / max(np.sqrt(np.mean(F[i] ** 2)), 1e-300)))
        V_star.append(V)
        W_star.append(W)
    psi1 = min(min(chain.K[i] - 0.5, chain.eta[i] * chain.beta[i], chain.eta[i] * chain.xi[i]) for i in range(2))
    L0 = 0.5 * float(z[0] @ z[0])
    offsets = ReferenceController(loop.chains, projection=False, coupling=False).offsets[j]
    w0 = loop.w0
    for i, (v_at, w_at, size) in enumerate(offsets):                        # (23) at t = 0
        V_err, W_err = V_star[i] - w0[v_at:v_at + size], W_star[i] - w0[w_at:w_at + size]
        if chain.xi[i] > 0:
            L0 += 0.5 * float(V_err @ V_err) / chain.xi[i]
        if chain.beta[i] > 0:
            L0 += 0.5 * float(W_err @ W_err) / chain.beta[i]
    norm = np.linalg.norm(z, axis=1)
    half = t >= t[-1] / 2
    measured = float(np.max(norm[half]))
    if psi1 <= 0:
        inf = float("inf")
        algebra = LyapunovAlgebra(L0, psi1, psi2, inf, inf, -inf, False, None)
        return ChainBound(ch.name, psi1, psi2, L0, measured, inf, inf, True, inf, tuple(residual),
                          psi2_lstsq, algebra)
    algebra = lyapunov_algebra(L0, psi1, psi2)
    bound_half = float(np.sqrt(2 * np.max(algebra.bound([t[-1] / 2, t[-1]]))))   # monotone in t
    return ChainBound(ch.name, float(psi1), float(psi2), float(L0), measured, bound_half,
                      float(np.sqrt(2 * algebra.ultimate)), measured <= bound_half,
                      bound_half / max(measured, 1e-300), tuple(residual), float(psi2_lstsq), algebra)
