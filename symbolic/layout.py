"""The weight-vector layout of a controller (the one place it is defined; :class:`WeightLayout`
packs and unpacks it).

Chains in the order given; within a chain, steps ``i = 1..n``; within a step, first ``V_i``
(weights of ``F^_i``, ``size`` entries) then ``W_i`` (weights of ``G^_i``, ``size`` entries),
where ``size`` is that step's basis size (nodes, plus one for a bias basis, which is last).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["WeightBlock", "WeightLayout"]


@dataclass(frozen=True)
class WeightBlock:
    """One estimate's weights, stored at ``w[start:start + size]``.

    Parameters
    ----------
    chain : int
        Chain index (0-based).
    chain_name : str
    step : int
        Step of the chain (1-based).
    kind : str
        "V" (weights of F^) or "W" (weights of G^).
    start, size : int
        First index in the weight vector and number of weights.
    """

    chain: int
    chain_name: str
    step: int
    kind: str
    start: int
    size: int

    @property
    def slice(self) -> slice:
        """``slice(start, start + size)``."""
        return slice(self.start, self.start + self.size)


class WeightLayout:
    """The weight-vector layout of a controller (see the module docstring) with pack/unpack.

    Parameters
    ----------
    chains : sequence of ChainController
        The chain designs, in order (their ``name`` and per-step ``basis``).

    Attributes
    ----------
    blocks : tuple of WeightBlock
        Every block in layout order.
    nw : int
        Number of weights.
    """

    def __init__(self, chains: Sequence) -> None:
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
        """One block of the layout.

        Parameters
        ----------
        chain : int or str
            0-based index or chain name.
        step : int
            1-based.
        kind : str
            "V" or "W".

        Returns
        -------
        WeightBlock
            ``KeyError`` (naming the valid keys) when there is no such block.
        """
        index = self._names.get(chain, chain) if isinstance(chain, str) else chain
        block = self._index.get((index, step, kind))
        if block is None:
            raise KeyError(f"weight block {(chain, step, kind)!r}: no such block (chains "
                           f"{list(self._names)} or 0..{len(self._names) - 1}, steps from 1, kind 'V' or 'W')")
        return block

    def unpack(self, w) -> dict[tuple[int, int, str], np.ndarray]:
        """Split a weight vector into its blocks.

        Parameters
        ----------
        w : array_like (nw,)

        Returns
        -------
        dict of (int, int, str) to ndarray
            ``{(chain, step, kind): copy of the block}``.
        """
        w = np.asarray(w, dtype=float).reshape(-1)
        if w.size != self.nw:
            raise ValueError(f"weight vector has {w.size} entries, layout needs {self.nw}")
        return {(b.chain, b.step, b.kind): w[b.slice].copy() for b in self.blocks}

    def pack(self, parts) -> np.ndarray:
        """Assemble a weight vector from blocks; missing blocks are 0.

        Parameters
        ----------
        parts : mapping
            ``{(chain, step, kind): values}``; chain: 0-based index or name; values: one number
            for the whole block or ``size`` numbers.

        Returns
        -------
        ndarray (nw,)
        """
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
        """One label per weight.

        Returns
        -------
        list of str
            E.g. ``"z.2.W[9]"`` (chain name, step, kind, entry), in layout order.
        """
        return [f"{b.chain_name}.{b.step}.{b.kind}[{k}]" for b in self.blocks for k in range(b.size)]
