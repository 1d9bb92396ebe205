"""The analysis headline of nnbs demo says which loop a margin belongs to and in which unit (it
read "min GM 0.084" with neither)."""
from __future__ import annotations

import math


def test_headline_names_the_loop_and_the_unit(problem):
    from nnbs.analysis.report import analyze
    result = analyze(problem, simulate=False, Ts_grid=[1e-3])
    margins = {m["name"]: m for m in result.data["margins_sampled"]}
    gm = min(margins.values(), key=lambda m: m["gm"] if m["gm"] is not None else math.inf)
    pm = min(margins.values(), key=lambda m: m["pm"] if m["pm"] is not None else math.inf)
    assert (gm["name"], round(gm["gm"], 3), pm["name"], round(pm["pm"], 2)) == ("u3", 1.867, "u1", 30.14)
    assert (f"sampled margins: min GM {gm['gm']:.4g} (gain factor, {20 * math.log10(gm['gm']):.3g} dB, "
            f"loop broken at u3), min PM {pm['pm']:.4g} deg (at u1)") in result.headline()
