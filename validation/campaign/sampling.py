"""What run k of a campaign uses, from ``(seed, k)`` alone: its varied values (numpy's
counter-based Philox generator keyed by the seed, counter k) and the loop inputs of a chunk of
runs (initial states, parameter vectors, a stream of their measurement noise) for the compiled loop."""
from __future__ import annotations

from dataclasses import replace
from typing import Mapping, Sequence

import numpy as np

from nnbs.problem import Problem
from nnbs.sim.loop import LoopModel, NoiseStream
from nnbs.sim.sampled import loop_parameters

from .keys import Target
from .spec import CampaignSpec

__all__ = ["draw_values", "run_problem", "run_loop", "LoopInputs", "loop_inputs"]


def _generator(seed: int, run: int) -> np.random.Generator:
    """The parameter stream of run ``run`` (the noise stream, :func:`nnbs.sim.loop.noise_table`,
    uses another counter word, so the two never overlap)."""
    return np.random.Generator(np.random.Philox(key=int(seed), counter=[0, 0, 0, int(run)]))


def draw_values(spec: CampaignSpec, targets: Sequence[Target], runs: Sequence[int]) -> np.ndarray:
    """The value of every varied key in each run: one uniform or normal draw per key, in the
    spec's key order, from run k's own stream (seed, k).

    Parameters
    ----------
    spec : CampaignSpec
        The spec.
    targets : sequence of Target
        Its keys on the problem (:func:`~nnbs.campaign.keys.resolve_keys`).
    runs : sequence of int
        Run indices.

    Returns
    -------
    numpy.ndarray
        (len(runs), len(targets)), in the fields' units.
    """
    out = np.empty((len(runs), len(targets)))
    for row, k in enumerate(runs):
        rng = _generator(spec.seed, k)
        for col, ((_, dist), target) in enumerate(zip(spec.vary, targets)):
            if dist.kind == "normal":
                value = min(max(dist.a + dist.b * rng.standard_normal(), target.low), target.high)
            else:
                value = dist.a + (dist.b - dist.a) * rng.random()
                if dist.kind == "scale":
                    value *= target.nominal
            out[row, col] = value
    return out


def run_problem(problem: Problem, targets: Sequence[Target], values: Sequence[float]) -> Problem:
    """``problem`` with the values of one run (parameters by ``with_parameters``, gains by
    ``with_gains``, no recompile; ``x0``/``w0`` by ``dataclasses.replace``).

    Parameters
    ----------
    problem : Problem
        The nominal problem.
    targets : sequence of Target
        The varied keys.
    values : sequence of float
        One run's values (a row of :func:`draw_values`).

    Returns
    -------
    Problem
    """
    params = {t.key: float(v) for t, v in zip(targets, values) if t.kind == "parameter"}
    gains = {t.key: float(v) for t, v in zip(targets, values) if t.kind == "gain"}
    x0, w0 = np.array(problem.x0), np.array(problem.w0)
    for t, v in zip(targets, values):
        if t.kind == "x0":
            x0[t.index] = v
        elif t.kind == "w0":
            w0[t.index] = v
    changed = problem.with_parameters(params) if params else problem
    if any(t.kind in ("x0", "w0") for t in targets):
        changed = replace(changed, x0=x0, w0=w0)
    return changed.with_gains(gains) if gains else changed


def run_loop(loop: LoopModel, targets: Sequence[Target], values: Sequence[float]) -> LoopModel:
    """The sensor and actuator models of one run: ``loop`` with its varied lag time constants.

    Parameters
    ----------
    loop : LoopModel
        The campaign's.
    targets : sequence of Target
        The varied keys.
    values : sequence of float
        One run's values.

    Returns
    -------
    LoopModel
    """
    tau = list(loop.actuator_tau or ())
    for t, v in zip(targets, values):
        if t.kind == "actuator":
            tau[t.index] = float(v)
    return replace(loop, actuator_tau=tuple(tau)) if tau else loop


class LoopInputs:
    """The compiled loop's inputs for a chunk of runs.

    Parameters
    ----------
    s0 : numpy.ndarray
        Initial loop states (n, ns).
    P : numpy.ndarray
        Parameter vectors (n, np + ng [+ nu]): the plant's parameters, the gains, the lag's time
        constants (:func:`~nnbs.sim.sampled.loop_parameters`).
    noise : NoiseStream or None
        The runs' measurement noise (state units), drawn a window of samples at a time.
    """

    def __init__(self, s0: np.ndarray, P: np.ndarray, noise: NoiseStream | None) -> None:
        self.s0, self.P, self.noise = s0, P, noise


def loop_inputs(problem: Problem, spec: CampaignSpec, targets: Sequence[Target], runs: Sequence[int],
                values: np.ndarray, initial_state, gains: Mapping[str, float] | None = None,
                noise_buffer: np.ndarray | None = None) -> LoopInputs:
    """The loop inputs of a chunk of runs with their drawn values, without making a Problem
    per run.

    Parameters
    ----------
    problem : Problem
        The nominal problem.
    spec : CampaignSpec
        The spec (its sensor model and seed).
    targets : sequence of Target
        The varied keys.
    runs : sequence of int
        Run indices (n,).
    values : numpy.ndarray
        Their values (n, keys), see :func:`draw_values`.
    initial_state : callable
        ``initial_state(x0, w0) -> s0`` of the compiled horizon.
    gains : mapping of str to float, optional
        Gains and initial bias weights of every run in place of the problem's
        (:meth:`~nnbs.problem.Problem.gain_inputs`); the varied keys are set after them.
    noise_buffer : numpy.ndarray, optional
        C-contiguous float64 (>= n, NOISE_WINDOW, nx) that the noise windows are drawn into (its
        first n runs), in place of a new array (:class:`~nnbs.sim.loop.NoiseStream`): a caller
        running batch after batch reuses one.

    Returns
    -------
    LoopInputs
    """
    n = len(runs)
    row, w0 = loop_parameters(problem, spec.loop), problem.w0
    ng = len(problem.controller.gain_names)
    if gains:
        row[problem.plant.np:problem.plant.np + ng], w0 = problem.gain_inputs(gains)
    P = np.tile(row, (n, 1))
    X0 = np.tile(problem.x0, (n, 1))
    W0 = np.tile(w0, (n, 1))
    columns = {"parameter": P, "gain": P[:, problem.plant.np:], "actuator": P[:, problem.plant.np + ng:],
               "x0": X0, "w0": W0}
    for col, t in enumerate(targets):
        columns[t.kind][:, t.index] = values[:, col]
    s0 = np.stack([initial_state(x, w) for x, w in zip(X0, W0)]) if n else np.empty((0, 0))
    noise = NoiseStream(spec.loop, spec.seed, runs, buffer=noise_buffer) if spec.loop.noisy else None
    return LoopInputs(s0, P, noise)
