"""The claims study's rows on the theory: finite time (row 1), Theorem 4 (row 2) and what the
network learns (row 3); runs on the fast path, measured figures, the verdict
(:mod:`nnbs.claims.verdicts`) and the data of each row's plot."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from nnbs.problem import Problem
from nnbs.sim.fast import compile_horizon

from . import variants as V
from .decay import fit_decay, time_to_band
from .settings import Claim, ClaimsSettings, tracking_run
from .uub import chain_bound
from .verdicts import finite_time_verdict, learning_verdict, uub_verdict

__all__ = ["finite_time_claim", "uub_claim", "ABLATIONS", "learning_claim"]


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
    run = tracking_run(problem, settings)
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
    base = tracking_run(problem, settings)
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
