"""Closed-loop simulation of a :class:`~validation.problem.Problem`.

* :func:`simulate_sampled`: the sampled-data loop of SPEC 4/6 (controller at ``t_k = k Ts``,
  zero-order hold, one classical RK4 plant step per sample, forward-Euler weight step). The
  whole horizon is one CasADi ``mapaccum`` recursion evaluated in a single call.
* :func:`simulate_continuous`: plant and weights as one ODE (adaptive CVODES, BDF or Adams),
  integrated chunk by chunk so that divergence and integrator stalls are reported with a time.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .problem import Problem

__all__ = ["SimulationResult", "simulate_sampled", "simulate_continuous", "simulate", "sampled_result",
           "horizon_function", "sampled_step_function", "closed_loop_ode", "rk4_step", "block_length",
           "plant_step_function", "first_bad_sample", "PlantStepper", "references"]

#: Most weight snapshots kept per run (the full weight history of a 10 kHz run is ~250 MB).
MAX_WEIGHT_RECORDS = 2000
#: Seconds of simulated time per CVODES call in the continuous run.
CONTINUOUS_CHUNK = 0.1


@dataclass(eq=False)
class SimulationResult:
    """Trajectories on a common grid ``t`` (K,), s. ``x`` (K, nx), ``r`` (K, nr), ``u`` and ``Uz``
    (K, nu) command and dead-zone output, ``z`` and ``G_hat`` (K, nsteps) errors and floored
    G^ estimates, ``w`` (M, nw) weights at times ``t_w`` (M,). ``status`` is "ok", "diverged"
    (first sample with a non-finite or out-of-bound state, at ``status_time``; arrays end there)
    or "stalled" (the integrator gave up at ``status_time``)."""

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
        return self.status == "diverged"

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
        time and G^ floor fraction; see :func:`validation.metrics.compute_metrics`."""
        from .metrics import compute_metrics
        return compute_metrics(self, window_start=window_start)

    def plot(self, out_dir, prefix: str = "") -> list:
        """Write the paper-layout figures (PNG) to ``out_dir``; returns their paths."""
        from .figures import plot_result
        return plot_result(self, out_dir, prefix=prefix)

    def save(self, path) -> None:
        """Write the trajectories to a compressed ``.npz`` file."""
        np.savez_compressed(path, t=self.t, x=self.x, r=self.r, u=self.u, Uz=self.Uz, z=self.z,
                            G_hat=self.G_hat, t_w=self.t_w, w=self.w)


def first_bad_sample(x: np.ndarray, bound: float) -> int | None:
    """Index of the first row of ``x`` with a non-finite entry or one above ``bound``."""
    bad = ~np.all(np.isfinite(x) & (np.abs(np.nan_to_num(x, nan=np.inf)) <= bound), axis=1)
    return int(np.argmax(bad)) if bad.any() else None


def rk4_step(dynamics_uz: ca.Function, x, uz, t, Ts: float):
    """One classical RK4 step of ``x' = dynamics_uz(x, uz, t)`` over ``[t, t + Ts]``, ``uz`` held."""
    k1 = dynamics_uz(x, uz, t)
    k2 = dynamics_uz(x + Ts / 2 * k1, uz, t + Ts / 2)
    k3 = dynamics_uz(x + Ts / 2 * k2, uz, t + Ts / 2)
    k4 = dynamics_uz(x + Ts * k3, uz, t + Ts)
    return x + Ts / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def plant_step_function(problem: Problem) -> ca.Function:
    """``(x_k, u_k, t_k) -> x_{k+1}``: the dead-zone, then one RK4 step of the plant over one
    sample with ``Uz`` held (zero-order hold)."""
    x = ca.SX.sym("x", problem.plant.nx)
    u = ca.SX.sym("u", problem.controller.nu)
    t = ca.SX.sym("t")
    x_next = rk4_step(problem.plant.dynamics_uz, x, problem.plant.deadzones(u), t, problem.Ts)
    return ca.Function("plant_step", [x, u, t], [x_next], ["x", "u", "t"], ["x_next"])


class PlantStepper:
    """``step(x_k, u_k, t_k) -> x_{k+1}`` of :func:`plant_step_function` through CasADi's
    low-overhead buffer interface, for Python loops over samples (a compiled controller in the
    loop). Returns a new array (nx,) per call."""

    def __init__(self, problem: Problem) -> None:
        self._x, self._u = np.zeros(problem.plant.nx), np.zeros(problem.controller.nu)
        self._t, self._next = np.zeros(1), np.zeros(problem.plant.nx)
        self._buffer, self._eval = plant_step_function(problem).buffer()
        for i, array in enumerate((self._x, self._u, self._t)):
            self._buffer.set_arg(i, memoryview(array))
        self._buffer.set_res(0, memoryview(self._next))

    def __call__(self, x, u, t: float) -> np.ndarray:
        self._x[:], self._u[:], self._t[0] = x, u, t
        self._eval()
        return self._next.copy()


def references(problem: Problem, t: np.ndarray) -> np.ndarray:
    """The references ``r(t)`` (K, nr) at the times ``t`` (K,) s."""
    return np.array(problem.reference.map(len(t))(np.asarray(t)[None, :])).T.reshape(len(t), -1)


def sampled_step_function(problem: Problem) -> ca.Function:
    """One sample of the loop: ``(s_k = [x_k; w_k], t_k) -> (s_{k+1}, y_k)`` with
    ``y_k = [x_k; r_k; u_k; Uz_k; z_k; G_hat_k]``."""
    plant, ctrl = problem.plant, problem.controller
    nx = plant.nx
    s = ca.SX.sym("s", nx + ctrl.layout.nw)
    t = ca.SX.sym("t")
    x, w = s[:nx], s[nx:]
    r = problem.reference(t)
    u, w_next = ctrl.step(problem.Ts)(x, r, w)
    _, z, _, _, G_hat = ctrl.control(x, r, w)
    uz = plant.deadzones(u)
    x_next = plant_step_function(problem)(x, u, t)
    return ca.Function("sample", [s, t], [ca.vertcat(x_next, w_next), ca.vertcat(x, r, u, uz, z, G_hat)],
                       ["s", "t"], ["s_next", "y"], {"cse": True})


def block_length(N: int) -> int:
    """Samples per weight snapshot: the largest divisor of N not above ``ceil(N / MAX_WEIGHT_RECORDS)``."""
    d = max(1, math.ceil(N / MAX_WEIGHT_RECORDS))
    while N % d:
        d -= 1
    return d


def horizon_function(problem: Problem) -> tuple[ca.Function, int]:
    """The N-sample recursion as one Function ``(s_0, t_row (1, N)) -> (s at block ends (ns, N/d),
    y (ny, N))`` (nested ``mapaccum``), and the block length ``d``."""
    N = problem.samples
    d = block_length(N)
    block = sampled_step_function(problem).mapaccum("block", d)
    s0 = ca.MX.sym("s0", block.size1_in(0))
    tb = ca.MX.sym("t", 1, d)
    s_all, y = block(s0, tb)
    last = ca.Function("block_last", [s0, tb], [s_all[:, -1], y])
    return last.mapaccum("horizon", N // d), d


def _split_outputs(problem: Problem, y: np.ndarray) -> dict[str, np.ndarray]:
    """Columns of the stacked output rows ``[x; r; u; Uz; z; G_hat]`` (K, ny) by name."""
    sizes = {"x": problem.plant.nx, "r": problem.controller.nr, "u": problem.controller.nu,
             "Uz": problem.controller.nu, "z": problem.controller.nsteps,
             "G_hat": problem.controller.nsteps}
    out, start = {}, 0
    for name, size in sizes.items():
        out[name] = y[:, start:start + size]
        start += size
    return out


def _diagnostics(problem: Problem, t: np.ndarray, x: np.ndarray, w: np.ndarray) -> dict:
    """``r, u, Uz, z, G_hat`` at the samples of ``t`` (K,), ``x`` (K, nx), ``w`` (K, nw)."""
    K = len(t)
    r = references(problem, t)
    u, z, _, _, G_hat = problem.controller.control.map(K)(x.T, r.T, w.T)
    u = np.array(u).T
    Uz = np.array(problem.plant.deadzones.map(K)(u.T)).T
    return {"r": r, "u": u, "Uz": Uz, "z": np.array(z).T, "G_hat": np.array(G_hat).T}


def simulate_sampled(problem: Problem) -> SimulationResult:
    """The sampled-data closed loop of SPEC 4/6 over ``[0, T]``; arrays have N + 1 rows
    (the controller outputs of the last row are computed but never applied)."""
    start = time.perf_counter()
    horizon, d = horizon_function(problem)
    t = np.arange(problem.samples) * problem.Ts
    s_blocks, y = horizon(np.concatenate([problem.x0, problem.w0]), t[None, :])
    result = sampled_result(problem, np.array(s_blocks), np.array(y).T, d)
    result.wall_time = time.perf_counter() - start
    return result


def sampled_result(problem: Problem, s_blocks: np.ndarray, y: np.ndarray, d: int,
                   k0: int = 0) -> SimulationResult:
    """Assemble the result of one horizon evaluation: ``s_blocks`` (ns, N/d) states ``[x; w]`` at
    the block ends, ``y`` (N, ny) per-sample outputs, block length ``d``; ``k0``: index of the
    first sample (the horizon ran on ``t_k = (k0 + k) Ts``; the appended last row, the outputs
    at ``t_N``, is evaluated there)."""
    N, Ts, nx = problem.samples, problem.Ts, problem.plant.nx
    t = (int(k0) + np.arange(N + 1)) * Ts
    s_end = s_blocks[:, -1]
    cols = _split_outputs(problem, y)
    last = _diagnostics(problem, t[-1:], s_end[None, :nx], s_end[None, nx:])
    x = np.vstack([cols["x"], s_end[None, :nx]])
    arrays = {k: np.vstack([cols[k], last[k]]) for k in ("r", "u", "Uz", "z", "G_hat")}
    t_w = np.concatenate([t[:1], t[d::d]])
    w = np.vstack([problem.w0[None, :], s_blocks[nx:, :].T])
    result = SimulationResult(problem, "sampled", t, x, t_w=t_w, w=w, Ts=Ts, **arrays)
    _mark_divergence(result)
    return result


def _mark_divergence(result: SimulationResult) -> None:
    """Truncate ``result`` at its first diverged sample, if any, and set its status."""
    k = first_bad_sample(result.x, result.problem.divergence_bound)
    if k is None:
        return
    result.status, result.status_time = "diverged", float(result.t[k])
    result.message = (f"state left |x| <= {result.problem.divergence_bound:g} "
                      f"or became non-finite at t = {result.t[k]:.6g} s")
    for name in ("t", "x", "r", "u", "Uz", "z", "G_hat"):
        setattr(result, name, getattr(result, name)[: k + 1])
    keep = result.t_w <= result.t[k]
    result.t_w, result.w = result.t_w[keep], result.w[keep]


def closed_loop_ode(problem: Problem) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Continuous-time closed loop: state ``s = [x; w]``, time ``t``, and ``s' = [plant(x, u, t);
    w_dot]`` with ``u`` from (11), (17) and ``w_dot`` from (22) at ``r(t)``."""
    plant, ctrl = problem.plant, problem.controller
    s = ca.SX.sym("s", plant.nx + ctrl.layout.nw)
    t = ca.SX.sym("t")
    x, w = s[: plant.nx], s[plant.nx:]
    r = problem.reference(t)
    u = ctrl.control(x, r, w)[0]
    return s, t, ca.vertcat(plant.dynamics(x, u, t), ctrl.adaptation(x, r, w))


def simulate_continuous(problem: Problem) -> SimulationResult:
    """Continuous-time closed loop with CVODES (``problem.continuous``: method "bdf" or
    "adams", rtol, atol, ``max_steps`` per output interval, output grid ``output_dt`` s)."""
    start = time.perf_counter()
    cfg = problem.continuous
    s, t, ode = closed_loop_ode(problem)
    offset = ca.SX.sym("t_offset")
    per_chunk = max(1, int(round(CONTINUOUS_CHUNK / cfg.output_dt)))
    grid = np.arange(1, per_chunk + 1) * cfg.output_dt
    dae = {"x": s, "p": offset, "t": t, "ode": ca.substitute(ode, t, t + offset)}
    opts = {"abstol": cfg.atol, "reltol": cfg.rtol, "max_num_steps": cfg.max_steps,
            "linear_multistep_method": cfg.method, "newton_scheme": "direct"}
    if cfg.method == "adams":
        opts["nonlinear_solver_iteration"] = "functional"
    integrator = ca.integrator("closed_loop", "cvodes", dae, 0.0, grid, opts)
    n_out = int(round(problem.T / cfg.output_dt))
    times, states = [0.0], [np.concatenate([problem.x0, problem.w0])]
    status, status_time, message = "ok", None, ""
    while len(times) - 1 < n_out:
        t0 = times[-1]
        try:
            xf = np.array(integrator(x0=states[-1], p=t0)["xf"]).T
        except RuntimeError as exc:
            status, status_time = "stalled", t0
            message = f"CVODES ({cfg.method}) gave up after t = {t0:.6g} s: {str(exc).splitlines()[-1][:200]}"
            break
        take = min(per_chunk, n_out - (len(times) - 1))
        times.extend(t0 + grid[:take])
        states.extend(xf[:take])
        if first_bad_sample(xf[:take, : problem.plant.nx], problem.divergence_bound) is not None:
            break
    t_arr = np.array(times)
    s_arr = np.array(states)
    x, w = s_arr[:, : problem.plant.nx], s_arr[:, problem.plant.nx:]
    diag = _diagnostics(problem, t_arr, x, w)
    stride = max(1, math.ceil(len(t_arr) / MAX_WEIGHT_RECORDS))
    result = SimulationResult(problem, "continuous", t_arr, x, t_w=t_arr[::stride], w=w[::stride],
                              status=status, status_time=status_time, message=message, **diag)
    _mark_divergence(result)
    result.wall_time = time.perf_counter() - start
    return result


def simulate(problem: Problem, mode: str = "sampled") -> SimulationResult:
    """Run ``mode`` "sampled" or "continuous"."""
    if mode == "sampled":
        return simulate_sampled(problem)
    if mode == "continuous":
        return simulate_continuous(problem)
    raise ValueError(f"mode = {mode!r}: must be 'sampled' or 'continuous'")
