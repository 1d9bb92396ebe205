"""The result of a closed-loop run: :class:`SimulationResult`, the stacked per-sample output rows
``[x; r; u; Uz; z; G_hat]`` and the divergence test shared by every simulator."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nnbs import limits
from nnbs.problem import Problem

__all__ = ["MAX_WEIGHT_RECORDS", "SimulationResult", "first_bad_sample", "first_failure", "mark_divergence", "references",
           "output_layout", "output_rows", "split_outputs", "diagnostics"]

#: Most weight snapshots kept per run (the full weight history of a 10 kHz run is ~250 MB).
MAX_WEIGHT_RECORDS = 2000


@dataclass(eq=False)
class SimulationResult:
    """Trajectories on a common grid ``t`` (K,), s. ``x`` (K, nx), ``r`` (K, nr), ``u`` and ``Uz``
    (K, nu) command and dead-zone output, ``z`` and ``G_hat`` (K, nsteps) errors and floored
    G^ estimates, ``w`` (M, nw) weights at times ``t_w`` (M,). ``status`` is "ok", "diverged"
    (first sample with a state beyond the divergence bound, at ``status_time``; arrays end
    there), "non-finite" (first sample with NaN or +-inf anywhere in the loop, likewise) or
    "stalled" (the integrator gave up at ``status_time``)."""

    problem: Problem
    mode: str
    t: np.ndarray
    x: np.ndarray
    r: np.ndarray
    u: np.ndarray
    Uz: np.ndarray
    z: np.ndarray
    G_hat: np.ndarray
    t_w: np.ndarray
    w: np.ndarray
    status: str = "ok"
    status_time: float | None = None
    message: str = ""
    wall_time: float = 0.0
    Ts: float | None = field(default=None)

    @property
    def diverged(self) -> bool:
        """True when the run ended early because a state left its bound or a value became
        non-finite (status "diverged" or "non-finite")."""
        return self.status in ("diverged", "non-finite")

    @property
    def y(self) -> np.ndarray:
        """Outputs ``y_j = x_{j,1}`` (K, nr)."""
        return self.x[:, self.problem.plant.output_states]

    @property
    def error(self) -> np.ndarray:
        """Tracking errors ``y - r`` (K, nr)."""
        return self.y - self.r

    def metrics(self, window_start: float = 2.0) -> dict:
        """Per-channel RMSE and max |error| on ``[window_start, T]``, peak |u|, 2 % settling
        time and G^ floor fraction; see :func:`nnbs.sim.metrics.compute_metrics`."""
        from nnbs.sim.metrics import compute_metrics
        return compute_metrics(self, window_start=window_start)

    def plot(self, out_dir, prefix: str = "") -> list:
        """Write the paper-layout figures (PNG) to ``out_dir``; returns their paths."""
        from nnbs.sim.figures import plot_result
        return plot_result(self, out_dir, prefix=prefix)

    def save(self, path) -> None:
        """Write the trajectories to a compressed ``.npz`` file."""
        np.savez_compressed(path, t=self.t, x=self.x, r=self.r, u=self.u, Uz=self.Uz, z=self.z,
                            G_hat=self.G_hat, t_w=self.t_w, w=self.w)


def first_bad_sample(x: np.ndarray, bound: float) -> int | None:
    """Index of the first row of ``x`` with a non-finite entry or one above ``bound``."""
    bad = ~np.all(np.isfinite(x) & (np.abs(np.nan_to_num(x, nan=np.inf)) <= bound), axis=1)
    return int(np.argmax(bad)) if bad.any() else None


def references(problem: Problem, t: np.ndarray) -> np.ndarray:
    """The references ``r(t)`` (K, nr) at the times ``t`` (K,) s."""
    K = len(t)
    return np.array(problem.reference.map(K)(np.asarray(t)[None, :], problem.p)).T.reshape(K, -1)


def output_layout(problem: Problem) -> tuple[tuple[str, int], ...]:
    """The stacked per-sample output rows ``[x; r; u; Uz; z; G_hat]`` as ``(name, size)`` pairs
    (:func:`nnbs.limits.output_layout`): shared by the CasADi horizon, the fast path and the
    result assembly."""
    c = problem.controller
    return limits.output_layout(problem.plant.nx, c.nr, c.nu, c.nsteps)


def output_rows(problem: Problem) -> int:
    """Number of stacked output rows (:func:`nnbs.limits.output_rows`)."""
    c = problem.controller
    return limits.output_rows(problem.plant.nx, c.nr, c.nu, c.nsteps)


def split_outputs(problem: Problem, y: np.ndarray) -> dict[str, np.ndarray]:
    """Columns of the stacked output rows (K, ny) by name (views, see :func:`output_layout`)."""
    out, start = {}, 0
    for name, size in output_layout(problem):
        out[name] = y[:, start:start + size]
        start += size
    return out


def diagnostics(problem: Problem, t: np.ndarray, x: np.ndarray, w: np.ndarray) -> dict:
    """``r, u, Uz, z, G_hat`` at the samples of ``t`` (K,), ``x`` (K, nx), ``w`` (K, nw)."""
    K = len(t)
    r = references(problem, t)
    u, z, _, _, G_hat = problem.controller.control.map(K)(x.T, r.T, w.T)
    u = np.array(u).T
    Uz = np.array(problem.plant.deadzones.map(K)(u.T, problem.p)).T
    return {"r": r, "u": u, "Uz": Uz, "z": np.array(z).T, "G_hat": np.array(G_hat).T}


#: The per-sample signals checked for non-finite values, with the words a message uses.
_SIGNALS = (("x", "state x"), ("u", "command u"), ("Uz", "dead-zone output Uz"), ("z", "error z"),
            ("G_hat", "estimate G^"), ("r", "reference r"))


def first_failure(result: SimulationResult) -> tuple[int, str, str] | None:
    """The first sample at which ``result`` fails: ``(index, status, message)``, status
    "diverged" (a finite state beyond ``divergence_bound``) or "non-finite" (NaN or +-inf in the
    state, command, dead-zone output, errors, G^, reference or weights); None when it never fails."""
    failures = []   # (sample, 0 bound / 1 non-finite, signal order, message): the earliest wins
    for order, (name, words) in enumerate(_SIGNALS):
        values = getattr(result, name)
        bad = ~np.isfinite(values).all(axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            column = int(np.argmax(~np.isfinite(values[k])))
            failures.append((k, 1, order, f"{words}[{column}] = {values[k, column]} at t = {result.t[k]:.6g} s"))
    bad_w = ~np.isfinite(result.w).all(axis=1)
    if bad_w.any():
        m = int(np.argmax(bad_w))
        k = min(int(np.searchsorted(result.t, result.t_w[m])), len(result.t) - 1)
        failures.append((k, 1, len(_SIGNALS), f"weights non-finite by t = {result.t_w[m]:.6g} s"))
    bound = result.problem.divergence_bound
    k = first_bad_sample(result.x, bound)
    if k is not None and np.isfinite(result.x[k]).all():
        failures.append((k, 0, 0, f"state left |x| <= {bound:g} at t = {result.t[k]:.6g} s"))
    if not failures:
        return None
    k, kind, _, message = min(failures)
    return k, ("diverged", "non-finite")[kind], message


def mark_divergence(result: SimulationResult) -> None:
    """Truncate ``result`` at its first failed sample (see :func:`first_failure`), if any, and set
    its status, ``status_time`` and message (an earlier integrator message is kept after it)."""
    failure = first_failure(result)
    if failure is None:
        return
    k, status, message = failure
    result.status, result.status_time = status, float(result.t[k])
    result.message = message + (f"; {result.message}" if result.message else "")
    for name in ("t", "x", "r", "u", "Uz", "z", "G_hat"):
        setattr(result, name, getattr(result, name)[: k + 1])
    keep = result.t_w <= result.t[k]
    result.t_w, result.w = result.t_w[keep], result.w[keep]
