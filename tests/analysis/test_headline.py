"""The analysis headline of nnbs demo says which loop a margin belongs to and in which unit (it
read "min GM 0.084" with neither)."""
from __future__ import annotations

import math

import numpy as np


def test_headline_names_the_loop_and_the_unit(problem):
    from nnbs.analysis.report import analyze
    result = analyze(problem, simulate=False, Ts_grid=[1e-3])
    margins = {m["name"]: m for m in result.data["margins_sampled"]}
    gm = min(margins.values(), key=lambda m: m["gm"] if m["gm"] is not None else math.inf)
    pm = min(margins.values(), key=lambda m: m["pm"] if m["pm"] is not None else math.inf)
    assert (gm["name"], round(gm["gm"], 3), pm["name"], round(pm["pm"], 2)) == ("u3", 1.867, "u1", 30.14)
    assert (f"sampled margins: min GM {gm['gm']:.4g} (gain factor, {20 * math.log10(gm['gm']):.3g} dB, "
            f"loop broken at u3), min PM {pm['pm']:.4g} deg (at u1)") in result.headline()


def test_headline_says_what_a_gain_margin_below_one_means(two_chain, problem):
    """Chain y of the two-chain plant is open-loop unstable (y''' = -y'' - 2 sin y linearised has
    poles 0.348 +- 1.03j), so its loop at u1 goes unstable when that gain drops: GM below 1 on a
    stable loop. The headline says so; for "paper" (GM 1.867 at u3) it does not."""
    from nnbs.analysis.report import analyze
    poles = np.roots([1.0, 1.0, 0.0, 2.0])
    assert max(poles.real) > 0
    result = analyze(two_chain, simulate=False, Ts_grid=[1e-3])
    gm = min((m for m in result.data["margins_sampled"] if m["gm"] is not None), key=lambda m: m["gm"])
    assert result.data["sampled"]["radius_at_Ts"] < 1 and gm["name"] == "u1" and gm["gm"] < 1
    assert "loop broken at u1: unstable if that loop's gain drops to it)" in result.headline()
    paper = analyze(problem, simulate=False, Ts_grid=[1e-3])
    assert "unstable if" not in paper.headline()
