"""The Gaussian RBF network, eqs. (6), (19) (README, Deviations: the squared norm), in plain numpy:
the basis vector, one step's basis and the centre generators of a scenario's ``[network]``."""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["rbf", "RefBasis", "basis_size", "centres"]


def rbf(X: Any, centres: Any, widths: Any, bias: bool) -> np.ndarray:
    """Gaussian basis vector ``Theta(X)``, eq. (6) with the squared norm (README, Deviations):
    ``Theta_k = exp(-||X - c_k||^2 / (2 b_k^2))``, then a trailing 1 if ``bias``.

    Parameters
    ----------
    X : array_like
        The NN input (dim,).
    centres : array_like
        (l, dim).
    widths : array_like
        Scalar or (l,).
    bias : bool
        Append the constant entry.

    Returns
    -------
    numpy.ndarray
        (l + bias,).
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
    """One step's Gaussian basis.

    Parameters
    ----------
    centres : numpy.ndarray
        (l, dim).
    widths : numpy.ndarray
        (l,).
    bias : bool
        A constant entry last.
    """

    centres: np.ndarray
    widths: np.ndarray
    bias: bool = False

    @property
    def size(self) -> int:
        """Length of ``Theta`` (nodes plus the bias)."""
        return basis_size(self)


def basis_size(basis: Any) -> int:
    """Length of ``Theta`` of a basis (duck-typed: ``centres`` (l, dim) and ``bias``).

    Parameters
    ----------
    basis : object
        A :class:`RefBasis` or ``nnbs.symbolic``'s RBFBasis.

    Returns
    -------
    int
        ``l + bias``.
    """
    return int(np.atleast_2d(np.asarray(basis.centres)).shape[0]) + int(bool(basis.bias))


def centres(net: Any, dim: int) -> np.ndarray:
    """The Gaussian centres of a step from a scenario's ``[network]`` table (plain data).

    Parameters
    ----------
    net : mapping
        ``centres`` "diagonal" or "grid" with ``nodes`` and ``range``, or "explicit" ``points``.
    dim : int
        The step's NN input dimension.

    Returns
    -------
    numpy.ndarray
        (l, dim).
    """
    kind = net["centres"]
    if kind == "diagonal":
        lo, hi = net["range"]
        v = np.linspace(float(lo), float(hi), int(net["nodes"]))
        return np.repeat(v[:, None], dim, axis=1)
    if kind == "grid":
        lo, hi = net["range"]
        v = np.linspace(float(lo), float(hi), int(net["nodes"]))
        return np.array(list(itertools.product(v, repeat=dim)), dtype=float)
    if kind == "explicit":
        c = np.atleast_2d(np.asarray(net["points"], dtype=float))
        if c.shape[1] != dim:
            raise ValueError(f"explicit centres have dim {c.shape[1]}, NN input has dim {dim}")
        return c
    raise ValueError(f"network.centres = {kind!r}: unknown")
