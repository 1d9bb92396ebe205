"""The hand-written anchor step (``anchor_step.c``, README "Processor in the loop"): the C99 step
of the float "paper" controller that ``nnbs codegen --target``, ``nnbs bench`` and ``nnbs pil``
measure beside the generated one in the same run. Benchmark only, never part of the product."""
from __future__ import annotations

from pathlib import Path

from nnbs.codegen.build import CStep

__all__ = ["ANCHOR_DIR", "ANCHOR_DEFINES", "ANCHOR", "anchor_applies"]

#: Folder of ``anchor_step.c`` and ``anchor_step.h``.
ANCHOR_DIR = Path(__file__).resolve().parent
#: The anchor's ``-D`` macros for a harness (``NNBS_HEADER`` ... ``NNBS_NW``).
ANCHOR_DEFINES = ('-DNNBS_HEADER="anchor_step.h"', "-DNNBS_STATE=nnbs_anchor_state",
                  "-DNNBS_INIT=nnbs_anchor_init", "-DNNBS_STEP=nnbs_anchor_step",
                  *(f"-DNNBS_{k}=NNBS_ANCHOR_{k}" for k in ("NX", "NR", "NU", "NW")))
#: The anchor as a C step for :mod:`nnbs.codegen.targets` (sizes, host harness).
ANCHOR = CStep((ANCHOR_DIR / "anchor_step.c",), ANCHOR_DIR, ANCHOR_DEFINES, "nnbs_anchor_")


def anchor_applies(scenario: str, real: str) -> bool:
    """True when the anchor computes the same step: scenario "paper" in float (otherwise a
    generated/anchor ratio would compare unlike things)."""
    return scenario == "paper" and real == "float"
