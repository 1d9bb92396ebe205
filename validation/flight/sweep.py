"""The motor time constant at which a scenario's controller stops flying a RotorPy vehicle: one
flight per ``tau_m`` of a grid (the C controller, no side-by-side runs), status, failure time and
the attitude RMSE of each."""
from __future__ import annotations

import tempfile
from dataclasses import dataclass, replace

from nnbs.checks.loop import compiled_controller
from nnbs.problem import Problem

from .controllers import StepController
from .loop import ActuatorModel, FlightSettings, fly_loop
from .metrics import CHANNELS, flight_metrics
from .vehicles import Vehicle

__all__ = ["SweepResult", "sweep_motor_tau"]


@dataclass(frozen=True)
class SweepResult:
    """``rows``: one :func:`~nnbs.flight.metrics.flight_metrics` dict per ``taus`` entry (s)."""

    scenario: str
    vehicle: str
    T: float
    taus: tuple[float, ...]
    rows: tuple[dict, ...]

    def boundary(self) -> tuple[float | None, float | None]:
        """``(largest tau that flew before the first failure, first tau that failed)`` (s)."""
        flew = None
        for tau, row in zip(self.taus, self.rows):
            if row["status"] != "ok":
                return flew, tau
            flew = tau
        return flew, None

    def to_dict(self) -> dict:
        last, first = self.boundary()
        return {"scenario": self.scenario, "vehicle": self.vehicle, "T": self.T,
                "flights": [{"motor_tau": tau, **row} for tau, row in zip(self.taus, self.rows)],
                "largest_flying_tau": last, "first_failing_tau": first}

    def summary(self) -> str:
        """Markdown: one row per motor time constant, then the boundary."""
        lines = [f"Motor time-constant sweep: {self.scenario} on RotorPy {self.vehicle}, C controller, "
                 f"{self.T:g} s per flight", "",
                 "| motor tau (ms) | status | RMSE z [2,T] (m) | RMSE phi/theta/psi [2,T] (rad) | rotor at limit |",
                 "|---|---|---|---|---|"]
        for tau, row in zip(self.taus, self.rows):
            ch = row["channels"]
            status = row["status"] if row["status"] == "ok" else f"failed at {row['failure_time']:g} s ({row['failure']})"
            rms = lambda c: "-" if ch[c]["rmse"] is None else f"{ch[c]['rmse']:.3g}"   # noqa: E731
            lines.append(f"| {1e3 * tau:g} | {status} | {rms('z')} | {'/'.join(rms(c) for c in CHANNELS[1:])} | "
                         f"{100 * row['rotor_limit_share']:.1f} % |")
        last, first = self.boundary()
        lines += ["", "stops flying between "
                  f"{'-' if last is None else f'{1e3 * last:g}'} ms and {1e3 * first:g} ms" if first is not None
                  else "flew at every motor time constant of the sweep"]
        return "\n".join(lines)


def sweep_motor_tau(problem: Problem, vehicle: Vehicle, taus, settings: FlightSettings | None = None,
                    work_dir=None) -> SweepResult:
    """Fly ``problem``'s double C controller on ``vehicle`` once per motor time constant in
    ``taus`` (s, ascending), other settings from ``settings``."""
    settings = settings or FlightSettings()
    taus = tuple(float(v) for v in taus)
    if settings.T is not None:
        problem = replace(problem, T=float(settings.T))
    rows = []
    with tempfile.TemporaryDirectory(prefix="nnbs-sweep-") as tmp:
        compiled = compiled_controller(problem, work_dir or tmp, "double")
        for tau in taus:
            flown = vehicle.with_changes(motor_tau=tau, payload=settings.payload)
            run = fly_loop(problem, flown, StepController(compiled, "C double"),
                           replace(settings, actuator=ActuatorModel(settings.actuator.deadzone, tau)))
            rows.append(flight_metrics(run))
    return SweepResult(problem.name, vehicle.name, problem.T, taus, tuple(rows))
