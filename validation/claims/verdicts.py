"""The verdict rules of the claims study: pure functions of measured figures.

Each returns ``(verdict, reason)`` with ``verdict`` one of :data:`VERDICTS`; the thresholds are
module constants so that the report can state them.
"""
from __future__ import annotations

from collections import Counter
from typing import Mapping, Sequence

__all__ = ["VERDICTS", "MAJORITY", "LEARNING_GAIN", "LEARNING_MIN_GAIN", "DEADZONE_RMSE_FACTOR",
           "NOMINAL_RANGE", "SHORT_FRACTION", "finite_time_verdict", "uub_verdict", "learning_verdict",
           "deadzone_verdict", "short_time_verdict", "sample_rate_verdict"]

VERDICTS = ("holds", "holds_with_caveat", "does_not_hold")
#: Share of decay fits that must agree for a kind to count as the measured one.
MAJORITY = 0.75
#: RMSE(learning off) / RMSE(learning on), worst channel, above which learning "does the tracking".
LEARNING_GAIN = 2.0
#: ... and below which learning contributes nothing worth the name.
LEARNING_MIN_GAIN = 1.1
#: A dead-zone variant fails when it diverges or its RMSE exceeds this times the nominal one.
DEADZONE_RMSE_FACTOR = 3.0
#: Dead-zone scale factors that count as "near the nominal parameters".
NOMINAL_RANGE = (0.5, 2.0)
#: "In a short time": settled (2 % band) within this fraction of the scenario's horizon.
SHORT_FRACTION = 0.25


def _share(kinds: Sequence[str], kind: str) -> float:
    kinds = [k for k in kinds if k != "undetermined"]
    return Counter(kinds)[kind] / len(kinds) if kinds else 0.0


def finite_time_verdict(paper_kinds: Sequence[str], option_kinds: Sequence[str]) -> tuple[str, str]:
    """Finite-time convergence: ``paper_kinds`` are the decay kinds (:mod:`nnbs.claims.decay`)
    measured for the paper's laws, ``option_kinds`` those of the finite-time option."""
    if all(k == "undetermined" for k in paper_kinds):
        return "does_not_hold", "no decay could be measured (the runs failed or were too short)"
    ft, exp = _share(paper_kinds, "finite_time"), _share(paper_kinds, "exponential")
    opt = _share(option_kinds, "finite_time")
    tail = f"; with the finite-time option {100 * opt:.0f} % of the fits are finite time"
    if ft >= MAJORITY:
        return "holds", f"{100 * ft:.0f} % of the decay fits of the paper's laws are finite time" + tail
    slower = _share(paper_kinds, "slower_than_exponential")
    if exp + slower >= MAJORITY:
        return ("does_not_hold", f"{100 * exp:.0f} % of the decay fits of the paper's laws are "
                f"exponential, {100 * slower:.0f} % slower, {100 * ft:.0f} % finite time" + tail)
    return "holds_with_caveat", f"mixed: {100 * ft:.0f} % finite time, {100 * exp:.0f} % exponential" + tail


def uub_verdict(holds: Mapping[str, bool], ratios: Mapping[str, float], printed_ok: bool) -> tuple[str, str]:
    """Theorem 4: ``holds`` per channel (measured ultimate error within the bound of (28)),
    ``ratios`` bound / measured, ``printed_ok``: the algebra of (29)-(30) as printed is right."""
    failed = [c for c, ok in holds.items() if not ok]
    if failed:
        return "does_not_hold", f"the measured error exceeds the bound in {', '.join(failed)}"
    loose = min(ratios.values())
    reason = f"the bound holds in every channel, {loose:.3g}x or more above the measured error"
    if not printed_ok:
        return "holds_with_caveat", reason + "; (29)-(30) as printed are wrong (L(0) - psi2/psi1 is not a bound)"
    return ("holds_with_caveat", reason) if loose > 10 else ("holds", reason)


def learning_verdict(gain_paper: float, gain_best: float, best: str) -> tuple[str, str]:
    """What the network learns: ``gain_paper`` = worst-channel RMSE(learning off) / RMSE(paper),
    ``gain_best`` the same for the best adaptation-rate variant ``best``."""
    text = (f"learning off / on RMSE {gain_paper:.2f}x at the paper's rates (worst channel), "
            f"{gain_best:.2f}x with {best}")
    if gain_paper >= LEARNING_GAIN:
        return "holds", text
    if gain_best >= LEARNING_GAIN or gain_paper >= LEARNING_MIN_GAIN:
        return "holds_with_caveat", text
    return "does_not_hold", text


def deadzone_verdict(failures: Mapping[str, float]) -> tuple[str, str]:
    """No prior dead-zone knowledge: ``failures`` maps each failed variant's name to its scale
    factor (slope or breakpoint); an empty mapping means every variant tracked."""
    if not failures:
        return "holds", "every dead-zone variant tracks"
    near = {n: f for n, f in failures.items() if NOMINAL_RANGE[0] <= f <= NOMINAL_RANGE[1]}
    names = ", ".join(sorted(failures))
    if near:
        return "does_not_hold", f"fails near the nominal parameters: {', '.join(sorted(near))}"
    return "holds_with_caveat", f"tracks within x{NOMINAL_RANGE[0]:g}..x{NOMINAL_RANGE[1]:g}, fails at {names}"


def short_time_verdict(paper: Mapping[str, float | None], literal: Mapping[str, float | None],
                       horizon: float, literal_needs_fast_sampling: bool, name: str = "paper") -> tuple[str, str]:
    """"In a short time": 2 % settling times (s, None = not settled) per channel of the design
    ``name`` and of the literal reading at the rate it needs, against ``SHORT_FRACTION * horizon``."""
    limit = SHORT_FRACTION * horizon
    slow = [c for c, v in paper.items() if v is None or v > limit]
    worst = max((v for v in paper.values() if v is not None), default=float("nan"))
    if any(v is None for v in paper.values()):
        return "does_not_hold", f"'{name}' does not settle in {', '.join(c for c, v in paper.items() if v is None)}"
    if slow:
        return "holds_with_caveat", f"'{name}' settles by {worst:.3g} s, over {limit:g} s in {', '.join(slow)}"
    lit_ok = all(v is not None and v <= limit for v in literal.values())
    reason = f"'{name}' settles by {worst:.3g} s (limit {limit:g} s)"
    if literal_needs_fast_sampling or not lit_ok:
        return "holds_with_caveat", reason + "; the literal reading only with a fast sampler"
    return "holds", reason


def sample_rate_verdict(literal_status: Mapping[float, str], paper_status: Mapping[float, str],
                        nominal_Ts: float, name: str = "paper") -> tuple[str, str]:
    """Implementability: run status by sample time (s) of the literal reading and of the design
    ``name``."""
    ok = sorted(Ts for Ts, s in literal_status.items() if s == "ok")
    if not ok:
        return "does_not_hold", "the literal reading diverges at every tested rate"
    slowest = max(ok)
    paper_ok = max((Ts for Ts, s in paper_status.items() if s == "ok"), default=None)
    reason = (f"the literal reading tracks at {1 / slowest:.5g} Hz and faster, '{name}' down to "
              f"{'-' if paper_ok is None else f'{1 / paper_ok:.5g}'} Hz")
    if literal_status.get(nominal_Ts) == "ok":
        return "holds", reason
    return "holds_with_caveat", reason
