"""The inputs of a compiled loop's C calls: initial loop states, parameter vectors and noise
tables of a batch of problems, each checked against the loop's structure."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from nnbs.problem import Problem
from nnbs.sim.loop import LoopModel, NoiseStream
from nnbs.sim.sampled import loop_parameters, loop_state

__all__ = ["LoopInputs"]


class LoopInputs:
    """The inputs of the loop compiled for ``problem`` with the sensor and actuator models
    ``loop``.

    Parameters
    ----------
    problem : Problem
        The problem the loop was compiled for.
    loop : LoopModel

    Attributes
    ----------
    ns : int
        Loop state size: ``nx`` (and ``nx`` per sample of delay) plus ``nw``.
    """

    def __init__(self, problem: Problem, loop: LoopModel) -> None:
        self.problem, self.loop = problem, loop
        self.ns = len(loop_state(problem, loop))

    def of(self, problems: Sequence[Problem]) -> tuple[np.ndarray, np.ndarray]:
        """The initial loop states and parameter vectors of ``problems``.

        Parameters
        ----------
        problems : sequence of Problem
            They must have the structure of ``problem`` (the same plant sizes and
            controller structure, ``N``, ``Ts``); their gains may differ.

        Returns
        -------
        s0 : ndarray (runs, ns)
        P : ndarray (runs, np + ng [+ nu])
            Per run :func:`~nnbs.sim.sampled.loop_parameters`: the plant's parameters, the
            controller's gains, the lag's time constants of ``loop``.
        """
        ref = self.problem
        s0 = np.empty((len(problems), self.ns))
        P = np.empty((len(problems), self.n_parameters))
        names: dict[tuple[int, int], tuple[str, ...]] = {}   # per plant and controller: checked once
        np_, ng = ref.plant.np, len(ref.controller.gain_names)
        for i, p in enumerate(problems):
            structure = (id(p.plant), id(p.controller))
            if structure not in names:
                if (p.plant.nx, p.controller.layout.nw, p.plant.np) != \
                        (ref.plant.nx, ref.controller.layout.nw, ref.plant.np) \
                        or p.controller.structure != ref.controller.structure:
                    self._misfit(p)
                names[structure] = p.plant.parameter_names
            if (p.samples, p.Ts) != (ref.samples, ref.Ts):
                self._misfit(p)
            s0[i] = self.initial_state(p.x0, p.w0)
            parameters = p.parameters
            P[i, :np_] = [parameters[n] for n in names[structure]]
            P[i, np_:np_ + ng] = p.controller.gains
        if self.loop.actuator_tau is not None:
            P[:, np_ + ng:] = self.loop.actuator_tau
        return s0, P

    @property
    def n_parameters(self) -> int:
        """Entries of a run's parameter vector (:func:`~nnbs.sim.sampled.loop_parameters`): the
        plant's parameters, the controller's gains, the actuator lag's time constants."""
        return len(loop_parameters(self.problem, self.loop))

    def _misfit(self, problem: Problem) -> None:
        """Raise the error of a problem that does not fit the compiled loop."""
        ref = self.problem
        raise ValueError(f"problem {problem.name!r} does not fit this compiled horizon (N = "
                         f"{ref.samples}, Ts = {ref.Ts:g} s, nx = {ref.plant.nx}, nw = "
                         f"{ref.controller.layout.nw}, np = {ref.plant.np}, the controller's "
                         "structure): use compile_horizon(problem)")

    def initial_state(self, x0: np.ndarray, w0: np.ndarray) -> np.ndarray:
        """The loop state of an initial state and weights (:func:`~nnbs.sim.sampled.loop_state`:
        with a measurement delay the remembered states start at ``x0``; with a rate limit or a
        lag the actuator starts at the first command).

        Parameters
        ----------
        x0 : ndarray (nx,)
        w0 : ndarray (nw,)

        Returns
        -------
        ndarray (ns,)
        """
        return loop_state(self.problem, self.loop, x0, w0)

    def noise(self, noise: np.ndarray | NoiseStream | None, runs: int,
              stream: bool = False) -> np.ndarray | NoiseStream | None:
        """The noise tables of a call, checked against ``loop``.

        Parameters
        ----------
        noise : ndarray (runs, N + 1, nx), NoiseStream of ``runs`` runs, or None
        runs : int
        stream : bool
            Whether the call takes a NoiseStream (metrics-only runs do, full runs do not).

        Returns
        -------
        ndarray, NoiseStream or None
            The tables as C-contiguous float64, or the stream (None for a loop without noise).
        """
        if not self.loop.noisy:
            if noise is not None:
                raise ValueError("this horizon has no measurement noise input (LoopModel.noise_std)")
            return None
        nx = self.problem.plant.nx
        if isinstance(noise, NoiseStream):
            if not stream:
                raise ValueError("noise: full runs need the whole tables (runs, N + 1, nx); a NoiseStream is "
                                 "for metrics-only runs (CompiledHorizon.run_metrics)")
            if noise.table.shape != (runs, noise.rows, nx):
                raise ValueError(f"noise: a NoiseStream of {runs} runs and {nx} states is needed, got its table "
                                 f"{noise.table.shape}")
            return noise
        shape = (runs, self.problem.samples + 1, nx)
        if noise is None or np.shape(noise) != shape:
            raise ValueError(f"noise: a noisy loop needs a noise table of shape {shape}, got "
                             f"{None if noise is None else np.shape(noise)}")
        return np.ascontiguousarray(noise, dtype=float)
