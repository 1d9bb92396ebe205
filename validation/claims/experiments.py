"""The experiments of the claims study, one function per claim: runs (fast path), measured
figures, verdict (:mod:`nnbs.claims.verdicts`) and the data of its plot."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from nnbs.problem import Problem
from nnbs.sim.fast import compile_horizon

from . import variants as V
from .decay import fit_decay, time_to_band
from .uub import chain_bound
from .verdicts import (DEADZONE_RMSE_FACTOR, deadzone_failed, deadzone_verdict, finite_time_verdict,
                       learning_verdict, sample_rate_verdict, short_time_verdict, uub_verdict)

__all__ = ["ClaimsSettings", "QUICK", "FULL", "Claim", "finite_time_claim", "uub_claim", "learning_claim",
           "deadzone_claim", "failure_boundary", "short_time_claim", "sample_rate_claim"]


@dataclass(frozen=True)
class ClaimsSettings:
    """Sizes of the study.

    Parameters
    ----------
    horizon : float or None
        T of the tracking runs, s (None: the problem's own).
    decay_offsets : tuple of float
        Initial output errors of the decay runs (z in m; the angles get a third, in rad).
    decay_T : float
        Their horizon, s.
    slope_scales, breakpoint_scales : tuple of float
        Dead-zone factors of the sweep.
    literal_Ts, paper_Ts : tuple of float
        Sample times of the sample-rate row, s.
    rate_T : float or None
        Its horizon, s (None: ``horizon``).
    threads : int
        C threads of the batch runs.
    """

    horizon: float | None = None
    decay_offsets: tuple[float, ...] = (0.01, 0.03, 0.1, 0.3, 1.0)
    decay_T: float = 3.0
    slope_scales: tuple[float, ...] = (0.1, 0.25, 0.5, 2.0, 4.0, 8.0)
    breakpoint_scales: tuple[float, ...] = (0.1, 0.25, 0.5, 2.0, 3.0, 4.0, 10.0)
    literal_Ts: tuple[float, ...] = (1e-3, 5e-4, 2e-4, 1e-4, 5e-5)
    paper_Ts: tuple[float, ...] = (1e-2, 5e-3, 3e-3, 2e-3, 1e-3)
    rate_T: float | None = None
    threads: int = 2


#: The full study (the scenarios' own 20 s horizon).
FULL = ClaimsSettings()
#: ``nnbs claims --quick``: shorter horizons and fewer variants (the CI run).
QUICK = ClaimsSettings(horizon=6.0, decay_offsets=(0.1, 0.3, 1.0), decay_T=2.0, slope_scales=(0.5, 4.0),
                       breakpoint_scales=(0.5, 10.0), rate_T=2.0)


@dataclass
class Claim:
    """One row of the report.

    Parameters
    ----------
    id : str
        One of :data:`~nnbs.claims.CLAIM_IDS`.
    claim : str
        The claim in one line.
    where : str
        Where the paper makes it.
    experiment : str
        What is run.
    figures : dict
        The measured figures (numbers, JSON-ready).
    measured : str
        Their one-line text.
    verdict : str
        One of :data:`~nnbs.claims.VERDICTS`.
    reason : str
        Its one-line reason.
    plot : dict
        Data for the row's figure.
    """

    id: str
    claim: str
    where: str
    experiment: str
    figures: dict
    measured: str
    verdict: str
    reason: str
    plot: dict = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict:
        """The row as plain data (the figure's data left out)."""
        return {k: getattr(self, k) for k in ("id", "claim", "where", "experiment", "figures",
                                              "measured", "verdict", "reason")}


def _horizon(problem: Problem, settings: ClaimsSettings) -> Problem:
    return problem if settings.horizon is None else V.with_horizon(problem, settings.horizon)


def _ratio(a: float | None, b: float | None) -> float | None:
    """``a / b``, or None when either is missing (a run that did not finish) or ``b`` is 0."""
    return None if a is None or b is None or b == 0 else a / b


def _num(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


# ------------------------------------------------------------------------------------------------
# 1. Finite time
# ------------------------------------------------------------------------------------------------
def _decay_runs(problem: Problem, settings: ClaimsSettings) -> dict:
    """Perturbed starts of ``problem`` regulating to hover: fits, times to band, envelopes."""
    base = V.with_horizon(V.regulation(problem), settings.decay_T)
    offsets = [(e, e / 3, e / 3, e / 3) for e in settings.decay_offsets]
    results = V.run_metrics([V.perturbed_start(base, o) for o in offsets], settings.threads, keep=True)
    names = problem.channel_names
    band = {n: 0.01 * min(o[j] for o in offsets) for j, n in enumerate(names)}
    fits, times, status = {n: [] for n in names}, {n: [] for n in names}, []
    curves = {}
    for o, r in zip(offsets, results):
        status.append(r.status)
        if r.status != "ok":
            continue
        tail = r.t >= 2 * r.t[-1] / 3
        for j, n in enumerate(names):
            floor = float(np.max(np.abs(r.error[tail, j])))
            fits[n].append(fit_decay(r.t, r.error[:, j], floor))
            times[n].append(time_to_band(r.t, r.error[:, j], max(band[n], 3 * floor)))
        curves = {n: (r.t, np.abs(r.error[:, j])) for j, n in enumerate(names)}   # largest start last
    return {"offsets": offsets, "fits": fits, "times": times, "status": status, "band": band,
            "curves": curves}


def finite_time_claim(problem: Problem, option: Problem, settings: ClaimsSettings) -> Claim:
    """Decay of the tracking error from perturbed starts, the paper's laws against the option.

    Parameters
    ----------
    problem : Problem
        The design under test (a quadrotor problem made from a scenario).
    option : Problem
        The finite-time design.
    settings : ClaimsSettings
        The sizes of the study.
    Returns
    -------
    Claim
        The row: measured figures, verdict and the data of its figure.
    """
    runs = {"paper": _decay_runs(problem, settings), "option": _decay_runs(option, settings)}
    kinds = {k: [f.kind for fits in r["fits"].values() for f in fits] for k, r in runs.items()}
    verdict, reason = finite_time_verdict(kinds["paper"], kinds["option"])
    figures = {}
    for key, r in runs.items():
        figures[key] = {n: {"kinds": [f.kind for f in fits], "p": [f.p for f in fits],
                            "time_to_band": r["times"][n], "band": r["band"][n]}
                        for n, fits in r["fits"].items()}
        figures[key]["status"] = r["status"]
    figures["offsets"] = [list(o) for o in runs["paper"]["offsets"]]

    def p_range(key):
        ps = [f.p for fits in runs[key]["fits"].values() for f in fits if f.p is not None]
        return f"{min(ps):.2f}..{max(ps):.2f}" if ps else "-"
    measured = (f"rate exponent p (lambda ~ |e|^p; 0 = exponential, gamma - 1 = finite time): paper "
                f"{p_range('paper')}, option {p_range('option')} (gamma = {_gamma(option)}); "
                f"fits exponential/finite time: paper {kinds['paper'].count('exponential')}/"
                f"{kinds['paper'].count('finite_time')}, option {kinds['option'].count('exponential')}/"
                f"{kinds['option'].count('finite_time')} of {len(kinds['paper'])}")
    return Claim(
        "finite_time", "the tracking errors converge to a neighbourhood of the origin in finite time",
        "title, abstract, Lemma 1, Section V",
        f"regulation to hover without disturbance from output errors {list(settings.decay_offsets)} "
        f"(angles /3); decay law of the error envelope (rate exponent p of ln|e| against t) and time to "
        f"a band, for '{problem.name}' and for '{option.name}' (the finite-time option)",
        figures, measured, verdict, reason, plot={"runs": runs, "names": (problem.name, option.name)})


def _gamma(problem: Problem) -> str:
    gammas = sorted({c.finite_time.gamma for c in problem.controller.chains if c.finite_time is not None})
    return "/".join(f"{g:g}" for g in gammas) or "-"


# ------------------------------------------------------------------------------------------------
# 2. Theorem 4 (UUB)
# ------------------------------------------------------------------------------------------------
def uub_claim(problem: Problem, settings: ClaimsSettings) -> Claim:
    """The bound of (27)-(30) along one run against the measured ultimate error.

    Parameters
    ----------
    problem : Problem
        The design under test.
    settings : ClaimsSettings
        The sizes of the study.
    Returns
    -------
    Claim
        The row: measured figures, verdict and the data of its figure.
    """
    run = _horizon(problem, settings)
    result = V.run_metrics([run], settings.threads, keep=True)[0]
    if result.status != "ok":
        return Claim("uub", _UUB_CLAIM, "Theorem 4, (23)-(30)", _UUB_EXPERIMENT, {"status": result.status},
                     f"run {result.status}", "does_not_hold", f"the run {result.status}")
    bounds = [chain_bound(result, j) for j in range(len(run.channel_names))]
    holds = {b.channel: b.holds for b in bounds}
    ratios = {b.channel: b.ratio for b in bounds}
    printed_ok = all(b.algebra.printed_holds for b in bounds)
    verdict, reason = uub_verdict(holds, ratios, printed_ok)
    figures = {b.channel: {"psi1": b.psi1, "psi2": b.psi2, "psi2_lstsq": b.psi2_lstsq, "L0": b.L0,
                           "measured": b.measured, "bound": b.bound_half, "ultimate_bound": b.ultimate_bound,
                           "ratio": b.ratio, "fit_residual": list(b.fit_residual),
                           "printed_bound": b.algebra.printed_bound, "printed_radius": b.algebra.printed_radius}
               for b in bounds}
    psi1 = min(b.psi1 for b in bounds)
    measured = (f"psi1 = {psi1:.3g} 1/s (time constant {1 / psi1:.3g} s vs T = {run.T:g} s); "
                "bound / measured |z| over [T/2, T]: "
                + ", ".join(f"{b.channel} {b.ratio:.3g}x" for b in bounds)
                + f"; printed (29) L(0) - psi2/psi1 < L(0) in every channel: {not printed_ok}")
    return Claim("uub", _UUB_CLAIM, "Theorem 4, (23)-(30)", _UUB_EXPERIMENT, figures, measured, verdict,
                 reason, plot={"bounds": bounds})


_UUB_CLAIM = "errors and weight estimates are semi-globally uniformly ultimately bounded"
_UUB_EXPERIMENT = ("one run with the plant known: F_i, G_i of (15), ideal weights by ridge least squares on "
                   "the visited states, psi1, psi2 of (27)-(28), the bound sqrt(2 L_bound(t)) of the "
                   "comparison equation, against the measured |(z_1, z_2)|; the algebra of (29)-(30)")


# ------------------------------------------------------------------------------------------------
# 3. What the network learns (ablations)
# ------------------------------------------------------------------------------------------------
#: Ablation name -> how to derive it from the problem.
ABLATIONS = {
    "learning_off": V.learning_off,
    **{f"g_min_x{f:g}": (lambda f: lambda p: V.scale_floors(p, f, f"g_min_x{f:g}"))(f) for f in (0.5, 1, 2, 4)},
    **{f"xi_{x:g}": (lambda x: lambda p: V.set_rates(p, f"xi_{x:g}", xi=x))(x) for x in (0.2, 2, 5, 20)},
}


def learning_claim(problem: Problem, settings: ClaimsSettings) -> tuple[Claim, dict]:
    """The ablations on the same start.

    Parameters
    ----------
    problem : Problem
        The design under test.
    settings : ClaimsSettings
        The sizes of the study.

    Returns
    -------
    (Claim, dict)
        The row and the ``ablations`` mapping (name -> :func:`~nnbs.claims.variants.rmse_row`).
    """
    base = _horizon(problem, settings)
    results = V.run_metrics([base] + [make(base) for make in ABLATIONS.values()], settings.threads, keep=True)
    paper = results[0]
    ablations = {name: V.rmse_row(r.metrics()) for name, r in zip(ABLATIONS, results[1:])}
    ablations["learned_frozen"] = _learned_frozen(base, paper, settings)
    ref = V.rmse_row(paper.metrics())["rmse"]
    off = ablations["learning_off"]["rmse"]

    def gain(row):
        ratios = [_ratio(off[c], row["rmse"][c]) for c in ref]
        return 0.0 if row["status"] != "ok" or None in ratios else min(ratios)
    gain_paper = gain({"rmse": ref, "status": paper.status})
    rates = {n: gain(ablations[n]) for n in ablations if n.startswith("xi_")}
    best = max(rates, key=rates.get)
    verdict, reason = learning_verdict(gain_paper, rates[best], best)
    floor = {c: m["floor_fraction"] for c, m in paper.metrics()["channels"].items()}
    contribution = {c: None if _ratio(ref[c], off[c]) is None else 1 - _ratio(ref[c], off[c]) for c in ref}
    figures = {"paper_rmse": ref, "contribution": contribution, "gain_paper": gain_paper,
               "gain_by_rate": rates, "floor_fraction": floor}
    measured = ("learning's share of the RMSE (1 - paper / learning_off): "
                + ", ".join(f"{c} {_num(None if v is None else 100 * v, '.0f')} %" for c, v in contribution.items())
                + f"; best rate {best}: RMSE / paper "
                + ", ".join(f"{c} {_num(_ratio(ablations[best]['rmse'][c], ref[c]), '.2f')}" for c in ref)
                + "; G^ on its floor (step 2): "
                + ", ".join(f"{c} {_num(None if f[-1] is None else 100 * f[-1], '.0f')} %" for c, f in floor.items()))
    claim = Claim("learning", "one RBFNN per step learns the unknown dynamics, the disturbance and "
                  "the derivative of the virtual control", "Remark 1, contribution 1",
                  "ablations on the same runs: learning off (beta = xi = 0: the floors and the "
                  "feed-forward of w0 only), learnt weights frozen, g_min x0.5..x4, xi = 0.2, 2, 5, 20; "
                  "RMSE per channel",
                  figures, measured, verdict, reason, plot={"ablations": ablations, "paper": ref})
    return claim, ablations


def _learned_frozen(base: Problem, paper, settings: ClaimsSettings) -> dict:
    """The weights learnt by the end of the ``paper`` run, frozen (learning off), from the same start."""
    problem = V.learning_off(base)
    frozen = replace(problem, w0=np.asarray(paper.w[-1], dtype=float))
    return V.rmse_row(compile_horizon(problem).run(frozen).metrics())


# ------------------------------------------------------------------------------------------------
# 4. No prior dead-zone knowledge
# ------------------------------------------------------------------------------------------------
def deadzone_claim(problem: Problem, settings: ClaimsSettings) -> tuple[Claim, dict]:
    """Dead-zone slopes and breakpoints scaled, the controller untouched.

    Parameters
    ----------
    problem : Problem
        The design under test.
    settings : ClaimsSettings
        The sizes of the study.

    Returns
    -------
    (Claim, dict)
        The row and the sweep (name -> record with its ``factor``).
    """
    base = _horizon(problem, settings)
    specs = [(f"slope_x{f:g}", f, dict(slope=f)) for f in settings.slope_scales]
    specs += [(f"breakpoint_x{f:g}", f, dict(breakpoint=f)) for f in settings.breakpoint_scales]
    runs = V.run_metrics([base] + [V.scale_deadzones(base, n, **kw) for n, _, kw in specs], settings.threads)
    nominal = V.rmse_row(runs[0])["rmse"]
    if runs[0]["status"] != "ok":
        return Claim("deadzone_knowledge", _DZ_CLAIM, _DZ_WHERE, _DZ_EXPERIMENT, {"nominal": runs[0]["status"]},
                     f"the scenario itself {runs[0]['status']}", "does_not_hold",
                     "the nominal run does not finish"), {}
    sweep, failures = {}, {}
    for (name, factor, _), m in zip(specs, runs[1:]):
        row = V.rmse_row(m)
        sweep[name] = {**row, "factor": factor}
        if deadzone_failed(row["status"], row["rmse"], nominal):
            failures[name] = factor
    verdict, reason = deadzone_verdict(failures)
    boundary = failure_boundary(sweep, failures)
    worst = {n: max(r["rmse"][c] / nominal[c] for c in nominal) for n, r in sweep.items()
             if r["status"] == "ok" and V.finite(r["rmse"].values())}
    measured = ("worst-channel RMSE / nominal: " + ", ".join(
        f"{n} {worst[n]:.2f}" if n in worst else f"{n} {sweep[n]['status']}" for n in sweep)
        + f"; failed (diverged or > {DEADZONE_RMSE_FACTOR:g}x): {', '.join(failures) or 'none'}"
        + "".join(f"; {kind} boundary between x{a:g} and x{b:g}" for kind, (a, b) in boundary.items()))
    claim = Claim("deadzone_knowledge", _DZ_CLAIM, _DZ_WHERE, _DZ_EXPERIMENT,
                  {"nominal": nominal, "sweep": sweep, "failures": failures, "boundary": boundary},
                  measured, verdict, reason, plot={"nominal": nominal, "sweep": sweep})
    return claim, sweep


_DZ_CLAIM = "no prior knowledge of the dead-zone parameters is needed"
_DZ_WHERE = "abstract, contribution 3"
_DZ_EXPERIMENT = ("dead-zone slopes s_r, s_l and breakpoints h_r, h_l of every channel scaled, the "
                  "controller (including the feed-forward in w0, which uses s_r1) untouched; RMSE per channel")


def failure_boundary(sweep: dict, failures: dict) -> dict[str, tuple[float, float]]:
    """Per kind ("slope", "breakpoint"): the factors between which failures start, on the
    side of the nominal 1 where they do (the larger side if both fail).

    Parameters
    ----------
    sweep : dict
        Variant name (``slope_x<f>``, ``breakpoint_x<f>``) -> record with its ``factor``.
    failures : dict
        Failed variant name -> factor.

    Returns
    -------
    dict of str to (float, float)
        ``(last factor that tracks, first that fails)`` per kind with failures.
    """
    out = {}
    for kind in ("slope", "breakpoint"):
        factors = sorted({1.0} | {r["factor"] for n, r in sweep.items() if n.startswith(kind)})
        failed = {r["factor"] for n, r in sweep.items() if n.startswith(kind) and n in failures}
        for side in (factors[factors.index(1.0):], factors[:factors.index(1.0) + 1][::-1]):
            bad = [k for k, f in enumerate(side) if f in failed]
            if bad:
                out[kind] = (side[bad[0] - 1], side[bad[0]])
                break
    return out


# ------------------------------------------------------------------------------------------------
# 5. "In a short time" and 6. sample rate
# ------------------------------------------------------------------------------------------------
def short_time_claim(problem: Problem, literal: Problem, settings: ClaimsSettings) -> Claim:
    """2 % settling times of the design and of the literal reading at its own and at 10x its rate.

    Parameters
    ----------
    problem : Problem
        The design under test.
    literal : Problem
        The literal reading.
    settings : ClaimsSettings
        The sizes of the study.
    Returns
    -------
    Claim
        The row: measured figures, verdict and the data of its figure.
    """
    runs = [_horizon(problem, settings), _horizon(literal, settings),
            V.with_horizon(literal, _horizon(literal, settings).T, literal.Ts / 10)]
    metrics = V.run_metrics(runs, settings.threads)
    settle = [{c: m["channels"][c]["settling_time"] for c in m["channels"]} for m in metrics]
    needs_fast = metrics[1]["status"] != "ok" and metrics[2]["status"] == "ok"
    verdict, reason = short_time_verdict(settle[0], settle[2], problem.T, needs_fast, problem.name)
    fmt = lambda s: ", ".join(f"{c} {'-' if v is None else f'{v:.3g}'}" for c, v in s.items())
    rate = 1 / literal.Ts
    measured = (f"2 % settling (s): '{problem.name}' {fmt(settle[0])}; '{literal.name}' at {rate:g} Hz "
                f"{metrics[1]['status']}, at {10 * rate:g} Hz {fmt(settle[2])}")
    figures = {"paper": settle[0], "literal": {"status": metrics[1]["status"]},
               "literal_fast": settle[2], "literal_fast_Ts": runs[2].Ts}
    return Claim("short_time", "the output follows the reference in a short time despite the dead-zone "
                 "and the disturbance", "abstract, Section IV",
                 f"settling time into the 2 % band of max |r| per channel over a {runs[0].T:g} s run",
                 figures, measured, verdict, reason)


def sample_rate_claim(problem: Problem, literal: Problem, settings: ClaimsSettings) -> Claim:
    """Run status of the literal reading and of the design against the sample rate.

    Parameters
    ----------
    problem : Problem
        The design under test.
    literal : Problem
        The literal reading.
    settings : ClaimsSettings
        The sizes of the study.
    Returns
    -------
    Claim
        The row: measured figures, verdict and the data of its figure.
    """
    T = settings.rate_T or _horizon(problem, settings).T
    runs = [V.with_horizon(literal, T, Ts) for Ts in settings.literal_Ts]
    runs += [V.with_horizon(problem, T, Ts) for Ts in settings.paper_Ts]
    metrics = V.run_metrics(runs, settings.threads)
    n = len(settings.literal_Ts)
    status = lambda m: m["status"] if m["status"] == "ok" else f"{m['status']} at {m['status_time']:.3g} s"
    literal_status = {Ts: m["status"] for Ts, m in zip(settings.literal_Ts, metrics[:n])}
    paper_status = {Ts: m["status"] for Ts, m in zip(settings.paper_Ts, metrics[n:])}
    verdict, reason = sample_rate_verdict(literal_status, paper_status, literal.Ts, problem.name)
    rows = {"literal": {f"{1 / Ts:.5g} Hz": status(m) for Ts, m in zip(settings.literal_Ts, metrics[:n])},
            "paper": {f"{1 / Ts:.5g} Hz": status(m) for Ts, m in zip(settings.paper_Ts, metrics[n:])}}
    measured = "; ".join(f"'{name}': " + ", ".join(f"{k} {v}" for k, v in rows[key].items())
                         for key, name in (("literal", literal.name), ("paper", problem.name)))
    return Claim("sample_rate", "the controller has a low computational cost and is easy to implement "
                 "in practice", "contribution 1, Section V",
                 f"sampled-data runs of {T:g} s at several sample rates (1 kHz is the scenarios' rate)",
                 {**rows, "T": T}, measured, verdict, reason)
