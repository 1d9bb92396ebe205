"""One chain's controller design (:class:`ChainController`: its states, gains, bases and NN
inputs), the dimension of a step's NN input, and chains of one structure stepped by one Function
(:class:`ChainGroup`)."""
from __future__ import annotations

import numbers
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .finite_time import FiniteTime
from .gains import GAIN_FIELDS, gain_rule_problem
from .rbf import RBFBasis

__all__ = ["NN_INPUTS", "nn_input_dim", "ChainController", "ChainGroup"]

#: Choices for the RBF input ``X_i`` of step ``i`` (README, Deviations: the paper leaves it open).
NN_INPUTS = ("chain_states", "leading_states", "errors")


@dataclass(frozen=True, eq=False)
class ChainController:
    """Design of one chain's controller (order ``n = len(states)``).

    Parameters
    ----------
    states : tuple of int
        Indices into ``x`` of ``x_{j,1}..x_{j,n}``.
    K, g_min, beta, xi, eta : float or sequence of float
        One value per step, or one number for every step: gain (> 0, 1/s), G^ floor (>= 0, in
        the units of the step's input gain), adaptation rates (>= 0).
    basis : RBFBasis or sequence of RBFBasis
        One basis per step, or one shared by every step; its dimension must match ``inputs``.
    inputs : str
        The NN input ``X_i`` of step i: ``"chain_states"`` (``x_{j,1..n}``), ``"leading_states"``
        (``x_{j,1..i}``) or ``"errors"`` (``z_1..z_i``).
    include_reference : bool
        Append ``r`` to ``X_i``.
    name : str
        The chain's name (labels, generated comments).
    finite_time : FiniteTime, optional
        None (the paper's laws) or a :class:`~nnbs.symbolic.finite_time.FiniteTime` (``k`` one
        per step), which adds ``-k_i sig(z_i)^gamma`` inside the bracket of (11) and (17).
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
        for fname in GAIN_FIELDS:
            raw = getattr(self, fname)
            try:
                values = (float(raw),) * n if isinstance(raw, numbers.Real) else tuple(float(v) for v in raw)
            except (TypeError, ValueError):
                raise ValueError(f"ChainController[{self.name}].{fname} = {raw!r}: must be a number or "
                                 f"{n} numbers (one per step)") from None
            if len(values) != n:
                raise ValueError(f"ChainController[{self.name}].{fname}: needs {n} values "
                                 f"(one per step), got {len(values)}")
            for v in values:
                problem = gain_rule_problem(fname, v)
                if problem:
                    raise ValueError(f"ChainController[{self.name}].{fname} = {v}: {problem}")
            object.__setattr__(self, fname, values)
        object.__setattr__(self, "states", tuple(int(s) for s in self.states))
        object.__setattr__(self, "basis", (self.basis,) * n if isinstance(self.basis, RBFBasis)
                           else tuple(self.basis))
        if len(self.basis) != n:
            raise ValueError(f"ChainController[{self.name}].basis: needs {n} bases, got {len(self.basis)}")
        for i, basis in enumerate(self.basis):
            if not isinstance(basis, RBFBasis):
                raise ValueError(f"ChainController[{self.name}].basis[{i}]: must be an "
                                 f"nnbs.symbolic.RBFBasis, got {type(basis).__name__}")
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
        """Dimension of the NN input of a step.

        Parameters
        ----------
        i : int
            Step, 0-based.

        Returns
        -------
        int
        """
        return nn_input_dim(self.inputs, self.order, i, self.include_reference)


def nn_input_dim(inputs: str, order: int, i: int, include_reference: bool) -> int:
    """Dimension of the NN input ``X_i``.

    Parameters
    ----------
    inputs : str
        One of :data:`NN_INPUTS`.
    order : int
        The chain's order.
    i : int
        Step, 0-based.
    include_reference : bool

    Returns
    -------
    int
    """
    return (order if inputs == "chain_states" else i + 1) + int(include_reference)


@dataclass(frozen=True)
class ChainGroup:
    """Chains of one structure (order, NN inputs, bases, finite-time option on or off) and the
    one SX Function that steps each of them.

    Parameters
    ----------
    function : casadi.Function
        One chain's sampled-data step ``(xs (n), r, w_c (chain weights), p) -> (theta, u,
        w_c_next)``, ``p = [K; g_min; beta; xi; eta]`` (5n), with the finite-time option
        ``[...; k; gamma]`` (6n + 1); ``theta``: every basis value, first so that CasADi orders
        every ``exp`` before the sums (no caller needs to read it).
    chains : list of int
        The chain indices of the group.
    weights : list of int
        Their weight indices, chain-major.
    parameters : ndarray (len(chains), 5n or 6n + 1)
        One ``p`` row per chain.
    """

    function: ca.Function
    chains: list[int]
    weights: list[int]
    parameters: np.ndarray
