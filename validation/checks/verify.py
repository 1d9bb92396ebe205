"""``nnbs verify`` and ``nnbs codegen``: the generated C controller against the CasADi Function
and the numpy reference, at random points and in the 20 s sampled-data closed loop.

(1) random points over the operating region (states, references, weights): compiled C (double,
float) vs ``Controller.step`` vs :class:`validation.oracle.reference.ReferenceController`; (2) the
closed loop with the compiled C controller in the loop (plant advanced by RK4 exactly as
:func:`validation.sim.sampled.simulate_sampled` does) vs the all-Python run; (3) the float build
vs the double build along the loop. Relative errors are normwise per sample:
``max_k ||a_k - b_k||_inf / ||b_k||_inf``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from codegen.binding import load
from codegen.build import build
from codegen.generate import generate
from codegen.options import CodegenOptions

from validation.problem import Problem
from validation.scenarios.quadrotor import build_problem
from validation.oracle.reference import ReferenceController, chains_from_scenario
from validation.sim.plant import PlantStepper
from validation.sim.results import SimulationResult, references
from validation.sim.sampled import simulate_sampled

__all__ = ["CONTROLLER_NAME", "Check", "generate_variant", "random_points", "run_c_in_loop",
           "verify", "format_checks"]

#: Name of the controller a scenario builds (the quadrotor); the float variant appends "_f32".
CONTROLLER_NAME = "quadrotor"
#: Operating region of the random points: |x_i| <= 2, |r_j| <= 1, weights w0 +- 0.5.
STATE_BOUND, REFERENCE_BOUND, WEIGHT_SPREAD = 2.0, 1.0, 0.5


@dataclass(frozen=True)
class Check:
    """One line of the verify table: ``value`` passes when ``<= bound``, or when ``passed`` (a
    check that is not a number); neither given: reported only."""

    name: str
    value: float | str
    bound: float | str | None = None
    passed: bool | None = None

    @property
    def ok(self) -> bool:
        if self.passed is not None:
            return self.passed
        return self.bound is None or (isinstance(self.value, float) and self.value <= self.bound)


def variant_name(real: str) -> str:
    """``quadrotor`` for double, ``quadrotor_f32`` for float."""
    return CONTROLLER_NAME if real == "double" else f"{CONTROLLER_NAME}_f32"


def generate_variant(problem: Problem, out_dir, real: str = "double",
                     formulation: str = "chains") -> list[Path]:
    """Generate the C sources of ``problem``'s controller in precision ``real`` and CasADi
    ``formulation`` (see :data:`codegen.options.FORMULATIONS`) into ``out_dir``."""
    return generate(problem.controller, problem.Ts, problem.w0, variant_name(real), out_dir,
                    CodegenOptions(real=real, formulation=formulation))


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """``max_k ||a_k - b_k||_inf / ||b_k||_inf`` over the rows k."""
    return float(np.max(np.max(np.abs(a - b), axis=1) / np.maximum(np.max(np.abs(b), axis=1), 1e-300)))


def random_points(problem: Problem, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` random ``(x, r, w)`` rows over the operating region (see the module constants)."""
    rng = np.random.default_rng(seed)
    ctrl = problem.controller
    return (rng.uniform(-STATE_BOUND, STATE_BOUND, (n, ctrl.nx)),
            rng.uniform(-REFERENCE_BOUND, REFERENCE_BOUND, (n, ctrl.nr)),
            problem.w0 + rng.uniform(-WEIGHT_SPREAD, WEIGHT_SPREAD, (n, ctrl.layout.nw)))


def _c_points(c, X, R, W) -> tuple[np.ndarray, np.ndarray]:
    """u (n, nu) and new weights (n, nw) of the compiled controller ``c`` at the rows."""
    U, WN = np.empty((len(X), c.nu)), np.empty_like(W)
    for k in range(len(X)):
        c.weights = W[k]
        U[k] = c.step(X[k], R[k])
        WN[k] = c.weights
    return U, WN


def _point_checks(problem: Problem, scenario, compiled: dict, n: int) -> list[Check]:
    X, R, W = random_points(problem, n)
    U_ca, W_ca = (np.array(a).T for a in problem.controller.step(problem.Ts).map(n)(X.T, R.T, W.T))
    ref = ReferenceController(chains_from_scenario(scenario), projection=scenario.projection,
                              coupling=scenario.coupling)
    U_np, W_np = (np.array(a) for a in zip(*(ref.step(X[k], R[k], W[k], problem.Ts) for k in range(n))))
    U_c, W_c = _c_points(compiled["double"], X, R, W)
    U_f, W_f = _c_points(compiled["float"], X, R, W)
    checks = []
    for label, (u_a, w_a), (u_b, w_b), bound in (
            ("C double vs CasADi", (U_c, W_c), (U_ca, W_ca), 1e-12),
            ("C double vs numpy", (U_c, W_c), (U_np, W_np), 1e-12),
            ("CasADi vs numpy", (U_ca, W_ca), (U_np, W_np), 1e-12),
            ("C float vs C double", (U_f, W_f), (U_c, W_c), 1e-3)):
        for what, a, b in (("u", u_a, u_b), ("w_next", w_a, w_b)):
            checks.append(Check(f"{n} points, {label}: max abs err {what}", float(np.max(np.abs(a - b)))))
            checks.append(Check(f"{n} points, {label}: max rel err {what}", _rel(a, b), bound))
    return checks


def run_c_in_loop(problem: Problem, compiled) -> SimulationResult:
    """The sampled-data closed loop of :func:`simulate_sampled` with the compiled controller
    ``compiled`` (a :class:`codegen.binding.CompiledController`) computing ``u``."""
    start = time.perf_counter()
    N, Ts = problem.samples, problem.Ts
    t = np.arange(N + 1) * Ts
    R = references(problem, t)
    X, U = np.empty((N + 1, problem.plant.nx)), np.empty((N + 1, problem.controller.nu))
    Wh = np.empty((N + 1, problem.controller.layout.nw))
    plant = PlantStepper(problem)
    x = np.array(problem.x0, dtype=float)
    compiled.init()
    for k in range(N + 1):
        X[k], Wh[k] = x, compiled.weights
        U[k] = compiled.step(x, R[k])
        if k < N:
            x = plant(x, U[k], t[k])
    _, z, _, _, G_hat = problem.controller.control.map(N + 1)(X.T, R.T, Wh.T)
    Uz = np.array(problem.plant.deadzones.map(N + 1)(U.T)).T
    result = SimulationResult(problem, f"C {compiled.real}", t, X, R, U, Uz, np.array(z).T,
                              np.array(G_hat).T, t_w=t, w=Wh, Ts=Ts)
    result.wall_time = time.perf_counter() - start
    return result


def _same_2_digits(a: float | None, b: float | None) -> bool:
    """``a`` equals ``b`` to 2 significant digits (|a - b| <= half a unit of the 2nd digit of b)."""
    if a is None or b is None:
        return a is b
    return b == 0 and a == 0 or abs(a - b) <= 0.5 * 10 ** (math.floor(math.log10(abs(b))) - 1)


def _loop_checks(problem: Problem, compiled: dict) -> list[Check]:
    py = simulate_sampled(problem)
    runs = {real: run_c_in_loop(problem, compiled[real]) for real in ("double", "float")}
    c, f = runs["double"], runs["float"]
    T = f"{problem.T:g} s loop"
    checks = [Check(f"{T}: C double in the loop, wall time (s)", f"{c.wall_time:.2f}"),
              Check(f"{T}, C double vs Python: max |du|", float(np.max(np.abs(c.u - py.u)))),
              Check(f"{T}, C double vs Python: max |dx|", float(np.max(np.abs(c.x - py.x))), 1e-9),
              Check(f"{T}, C float vs C double: max rel du", _rel(f.u, c.u), 1e-3),
              Check(f"{T}, C float vs C double: max rel dx", _rel(f.x, c.x), 1e-3)]
    metrics = {name: r.metrics() for name, r in (("Python", py), ("C double", c), ("C float", f))}
    for ch in metrics["Python"]["channels"]:
        for key in ("rmse", "peak_u"):
            values = {name: m["channels"][ch][key] for name, m in metrics.items()}
            text = " / ".join("-" if v is None else f"{v:.4g}" for v in values.values())
            checks.append(Check(f"{T}, {ch} {key} (Python / C double / C float)", text,
                                "float = double to 2 digits",
                                _same_2_digits(values["C float"], values["C double"])))
    return checks


def format_checks(checks: list[Check]) -> str:
    """The verify table (Markdown)."""
    lines = ["| check | value | bound | ok |", "|---|---|---|---|"]
    for chk in checks:
        value = chk.value if isinstance(chk.value, str) else f"{chk.value:.3g}"
        bound = "-" if chk.bound is None else chk.bound if isinstance(chk.bound, str) else f"{chk.bound:g}"
        lines.append(f"| {chk.name} | {value} | {bound} | {'yes' if chk.ok else 'NO'} |")
    return "\n".join(lines)


def verify(scenario, work_dir, points: int = 10_000) -> list[Check]:
    """All checks of the module docstring for ``scenario``; sources and libraries go to ``work_dir``."""
    problem = build_problem(scenario)
    compiled = {}
    for real in ("double", "float"):
        src = Path(work_dir) / variant_name(real)
        generate_variant(problem, src, real)
        compiled[real] = load(build(src, variant_name(real)), variant_name(real))
    return _point_checks(problem, scenario, compiled, points) + _loop_checks(problem, compiled)
