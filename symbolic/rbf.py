"""Gaussian radial basis function network, eqs. (6) and (19).

``Theta_k(X) = exp(-||X - c_k||^2 / (2 b_k^2))`` (README, Deviations: the paper prints the
unsquared norm). An optional constant bias basis ``Theta_{l+1} = 1`` is appended.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["RBFBasis", "diagonal_centres", "grid_centres"]


@dataclass(frozen=True, eq=False)
class RBFBasis:
    """Gaussian basis; ``size = l + bias`` weights per estimate.

    Parameters
    ----------
    centres : array_like (l, dim)
        Node centres (units of the NN input).
    widths : array_like (l,) or float
        Widths ``b_k`` (> 0, units of the NN input).
    bias : bool
        Append the constant basis ``1``.
    """

    centres: np.ndarray
    widths: np.ndarray
    bias: bool = False

    def __post_init__(self) -> None:
        centres = np.atleast_2d(np.asarray(self.centres, dtype=float))
        widths = np.broadcast_to(np.asarray(self.widths, dtype=float), (centres.shape[0],)).copy()
        if centres.size == 0:
            raise ValueError("RBFBasis.centres: must hold at least one centre")
        if not np.all(np.isfinite(centres)):
            raise ValueError("RBFBasis.centres: must be finite")
        if not (np.all(np.isfinite(widths)) and np.all(widths > 0)):
            raise ValueError(f"RBFBasis.widths = {widths}: must be finite and > 0")
        centres.setflags(write=False)
        widths.setflags(write=False)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "widths", widths)

    @property
    def nodes(self) -> int:
        """Number of Gaussian nodes ``l``."""
        return self.centres.shape[0]

    @property
    def dim(self) -> int:
        """Input dimension of ``X``."""
        return self.centres.shape[1]

    @property
    def size(self) -> int:
        """Length of ``Theta`` (nodes, plus one for the bias)."""
        return self.nodes + int(self.bias)

    def __call__(self, X):
        """``Theta(X)``, eq. (6): a CasADi column of length ``size`` for a ``dim``-vector ``X``."""
        X = ca.vec(X) if not isinstance(X, (list, tuple)) else ca.vertcat(*X)
        if X.numel() != self.dim:
            raise ValueError(f"RBFBasis: input has {X.numel()} entries, centres have dim {self.dim}")
        theta = []
        for c, b in zip(self.centres, self.widths):
            diff = X - ca.DM(c)
            theta.append(ca.exp(ca.dot(diff, diff) * (-1.0 / (2.0 * b * b))))
        if self.bias:
            theta.append(1.0)
        return ca.vertcat(*theta)


def diagonal_centres(nodes: int, low: float, high: float, dim: int) -> np.ndarray:
    """Centres on the diagonal: node k has every input equal to ``v_k``, with ``v`` = ``nodes``
    evenly spaced values in ``[low, high]``.

    Parameters
    ----------
    nodes : int
    low, high : float
    dim : int
        Input dimension.

    Returns
    -------
    ndarray (nodes, dim)
    """
    values = np.linspace(low, high, nodes)
    return np.repeat(values[:, None], dim, axis=1)


def grid_centres(nodes: int, low: float, high: float, dim: int) -> np.ndarray:
    """Cartesian grid: ``nodes`` evenly spaced values in ``[low, high]`` on every axis.

    Parameters
    ----------
    nodes : int
        Values per axis.
    low, high : float
    dim : int
        Input dimension.

    Returns
    -------
    ndarray (nodes**dim, dim)
        The last axis varying fastest.
    """
    values = np.linspace(low, high, nodes)
    return np.array(list(itertools.product(values, repeat=dim)), dtype=float)
