"""The hand-written anchor step (``anchor_step.c``, README "Processor in the loop"): the C99 step
of the float "paper" controller that ``nnbs codegen --target``, ``nnbs bench`` and ``nnbs pil``
measure beside the generated one in the same run. Benchmark only, never part of the product."""
from __future__ import annotations

from pathlib import Path

from ..build import CStep, harness_defines

__all__ = ["ANCHOR_DIR", "ANCHOR", "anchor_applies"]

#: Folder of ``anchor_step.c`` and ``anchor_step.h``.
ANCHOR_DIR = Path(__file__).resolve().parent
#: The anchor as a C step for harnesses, :mod:`nnbs.codegen.targets` (sizes, host timing) and the
#: firmware.
ANCHOR = CStep((ANCHOR_DIR / "anchor_step.c",), ANCHOR_DIR, harness_defines("anchor_step.h", "nnbs_anchor"),
               "nnbs_anchor_")


def anchor_applies(scenario: str, real: str) -> bool:
    """Whether the anchor computes the same step as a scenario's controller.

    Parameters
    ----------
    scenario : str
        Scenario (problem) name.
    real : str
        "double" or "float".

    Returns
    -------
    bool
        True for "paper" in float only (otherwise a generated/anchor ratio would compare unlike
        things).
    """
    return scenario == "paper" and real == "float"
