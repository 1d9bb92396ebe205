"""Sensor and actuator models of the sampled loop: Gaussian measurement noise per state and
sample, a measurement delay of whole samples, and on the command a saturation, a rate limit, the
dead-zone (the plant's) and a first-order lag per input (the motors). All off by default
(:class:`LoopModel()`): the loop is then exactly the nominal one."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

__all__ = ["LoopModel", "noise_table", "NoiseStream", "NOISE_WINDOW"]

#: Samples of noise that :class:`NoiseStream` draws at a time per run still going.
NOISE_WINDOW = 1000


#: ``field -> (rule, check)`` of the per-entry vectors of :class:`LoopModel`.
_VECTORS = {"noise_std": (">= 0 and finite", lambda v: v >= 0 and math.isfinite(v)),
            "saturation": ("> 0", lambda v: v > 0),
            "rate_limit": ("> 0", lambda v: v > 0),
            "actuator_tau": (">= 0 and finite", lambda v: v >= 0 and math.isfinite(v))}


@dataclass(frozen=True)
class LoopModel:
    """Sensor and actuator models of the sampled loop.

    Parameters
    ----------
    noise_std : sequence of float (nx,), optional
        Standard deviation of the Gaussian noise added to each state the controller sees, per
        sample (state units).
    delay_samples : int
        The controller sees ``x_{k - delay}`` (``x0`` before the start).
    saturation : sequence of float (nu,), optional
        ``|u_j|`` limit of each command (input units; ``inf`` = no limit).
    rate_limit : sequence of float (nu,), optional
        Largest change of each applied command per second (input units / s; ``inf`` = none):
        ``u_k = u_{k-1} + clip(u_sat_k - u_{k-1}, -R Ts, R Ts)`` (the first sample unlimited).
    actuator_tau : sequence of float (nu,), optional
        Time constant of a first-order lag ``a' = (D(u) - a) / tau`` per input, after the
        dead-zone (s; 0 = no lag on that input): the motors. The dead-zone output is held over
        the sample (ZOH) and the lag solved exactly, ``a(t_k + h) = D(u_k) + (a_k - D(u_k))
        exp(-h / tau)``, at the RK4 stage times of the plant step (the plant sees the lagging
        input, as RotorPy integrates its motors with its rigid body); ``a_0 = D(u_0)`` (the
        motors at the first command, as a flight starts with the rotors at hover). The values are
        inputs of the compiled loop (a campaign varies ``actuator.tau[i]`` without recompiling).

    Notes
    -----
    The command path is: controller, saturation, rate limit, dead-zone, lag, plant. The outputs
    of a run keep the true state ``x`` (metrics are on the true tracking error), the applied
    (saturated, rate-limited) command ``u`` and its dead-zone ``Uz`` (before the lag).
    """

    noise_std: tuple[float, ...] | None = None
    delay_samples: int = 0
    saturation: tuple[float, ...] | None = None
    rate_limit: tuple[float, ...] | None = None
    actuator_tau: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name, (rule, ok) in _VECTORS.items():
            value = getattr(self, name)
            if value is not None:
                value = tuple(float(v) for v in np.ravel(value))
                if not value or not all(ok(v) for v in value):
                    raise ValueError(f"LoopModel.{name} = {value!r}: must be numbers {rule}")
                object.__setattr__(self, name, value)
        if isinstance(self.delay_samples, bool) or int(self.delay_samples) != self.delay_samples \
                or self.delay_samples < 0:
            raise ValueError(f"LoopModel.delay_samples = {self.delay_samples!r}: must be an integer >= 0")
        object.__setattr__(self, "delay_samples", int(self.delay_samples))

    @property
    def noisy(self) -> bool:
        """True when the sample function takes a noise input."""
        return self.noise_std is not None and any(v > 0 for v in self.noise_std)

    @property
    def active(self) -> bool:
        """False for the nominal loop (no noise, no delay, no saturation, rate limit or lag)."""
        return self.noisy or self.delay_samples > 0 or self.saturation is not None or self.remembers

    @property
    def structure(self) -> LoopModel:
        """This model with the lag's time constants (inputs of the compiled loop) set to 1: equal
        for models that compile to the same loop."""
        return self if self.actuator_tau is None else replace(self, actuator_tau=(1.0,) * len(self.actuator_tau))

    @property
    def remembers(self) -> bool:
        """True when the loop state carries the actuator's state (a rate limit or a lag)."""
        return self.rate_limit is not None or self.actuator_tau is not None

    def check(self, nx: int, nu: int) -> None:
        """Raise ``ValueError`` when the sizes do not fit a plant with ``nx`` states, ``nu`` inputs.

        Parameters
        ----------
        nx, nu : int
            The plant's states and inputs.
        """
        for name, n in (("noise_std", nx), ("saturation", nu), ("rate_limit", nu), ("actuator_tau", nu)):
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise ValueError(f"LoopModel.{name} = {list(value)}: must have {n} entries, not {len(value)}")


def _noise_generator(seed: int, run: int) -> np.random.Generator:
    """The noise stream of run ``run`` of a campaign seeded ``seed``."""
    return np.random.Generator(np.random.Philox(key=int(seed), counter=[0, 0, 1, int(run)]))


def noise_table(loop: LoopModel, samples: int, seed: int, run: int) -> np.ndarray:
    """The measurement noise of one run of a campaign: a counter-based stream (numpy's Philox
    keyed by ``seed``, counter ``run``), so it depends on ``(seed, run)`` alone, never on
    threads, workers or order.

    Parameters
    ----------
    loop : LoopModel
        Its ``noise_std`` (nx,).
    samples : int
        Samples of the run.
    seed, run : int
        The campaign's seed and the run's index.

    Returns
    -------
    numpy.ndarray
        (samples + 1, nx), state units: row k is the noise of sample k (:class:`NoiseStream`'s
        one window of the whole run).
    """
    return NoiseStream(loop, seed, [run], rows=samples + 1).draw(0, samples + 1, np.ones(1, dtype=bool))[0]


class NoiseStream:
    """The noise tables of some runs of a campaign (the values of :func:`noise_table`), drawn a
    window of samples at a time and only for the runs still going: a run that ends early never
    draws the rest of its table. Each run's generator goes on from window to window, so the
    windows put together are its table bit for bit.

    Parameters
    ----------
    loop : LoopModel
        Its ``noise_std`` (nx,).
    seed : int
        The campaign's seed.
    runs : sequence of int
        The runs' indices.
    rows : int, optional
        Samples per window (>= 1; default: the buffer's, else :data:`NOISE_WINDOW`).
    buffer : numpy.ndarray, optional
        C-contiguous float64 (>= len(runs), rows, nx) to draw into (its first runs) in place of a
        new array: a caller drawing batch after batch reuses one.

    Attributes
    ----------
    rows : int
        Samples per window.
    table : numpy.ndarray
        (len(runs), rows, nx): after :meth:`draw`, row r of run i is its noise at sample
        ``start + r``.
    """

    def __init__(self, loop: LoopModel, seed: int, runs: Sequence[int], rows: int | None = None,
                 buffer: np.ndarray | None = None) -> None:
        self._std = np.asarray(loop.noise_std, dtype=float)
        self._generators = [_noise_generator(seed, k) for k in runs]
        if rows is None:
            rows = NOISE_WINDOW if buffer is None or buffer.ndim != 3 else buffer.shape[1]
        rows = int(rows)
        if rows < 1:
            raise ValueError(f"NoiseStream rows = {rows}: must be >= 1 (samples per window)")
        n, shape = len(self._generators), (rows, self._std.size)
        if buffer is None:
            buffer = np.empty((n, *shape))
        elif (len(buffer) < n or buffer.shape[1:] != shape or buffer.dtype != np.float64
              or not buffer.flags.c_contiguous):
            raise ValueError(f"NoiseStream buffer: {buffer.dtype} {buffer.shape}, must be C-contiguous float64 "
                             f"(>= {n}, {rows}, {self._std.size})")
        self.table = buffer[:n]
        self.rows = rows
        self._next = 0

    def draw(self, start: int, stop: int, going: np.ndarray) -> np.ndarray:
        """Draw samples ``start .. stop - 1`` (the window after the last one drawn, at most
        ``rows``) of the runs ``going``, into the first rows of ``table``.

        Parameters
        ----------
        start, stop : int
            Samples.
        going : ndarray of bool (runs,)
            The runs to draw for (a run left out is never drawn for again).

        Returns
        -------
        numpy.ndarray
            ``table``.
        """
        if start != self._next or not 0 < stop - start <= self.rows:
            raise ValueError(f"NoiseStream.draw({start}, {stop}): the next window starts at sample {self._next} "
                             f"and holds 1 to {self.rows} samples")
        for i in np.flatnonzero(going):
            part = self.table[i, :stop - start]
            self._generators[i].standard_normal(out=part)
            np.multiply(part, self._std, out=part)
        self._next = stop
        return self.table
