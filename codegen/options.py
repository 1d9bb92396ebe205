"""Code-generation and compiler settings (one validated dataclass, explicit defaults)."""
from __future__ import annotations

import os
import shlex
from dataclasses import dataclass, field

__all__ = ["DEFAULT_CFLAGS", "REALS", "FORMULATIONS", "CodegenOptions"]

#: Host compiler flags; ``NNBS_CFLAGS`` in the environment replaces them.
DEFAULT_CFLAGS = "-std=c99 -O2 -Wall -Wextra -Werror -pedantic"
#: Choices of ``CodegenOptions.real``.
REALS = ("double", "float")
#: Choices of ``CodegenOptions.formulation``: "chains" = CasADi's code of one chain's step per
#: chain structure, called by the wrapper in a loop over the chains (no copies of mapped outputs,
#: no null checks: the wrapper passes every buffer); "mx" = one MX step function that ``map``s
#: the chain function over the chains; "sx" = CasADi's fully unrolled scalar code (comparison).
FORMULATIONS = ("chains", "mx", "sx")


def _env_cflags() -> tuple[str, ...]:
    return tuple(shlex.split(os.environ.get("NNBS_CFLAGS", DEFAULT_CFLAGS)))


@dataclass(frozen=True)
class CodegenOptions:
    """``real``: C type of ``nnbs_real``/``casadi_real`` ("double" or "float"; float code uses
    single-precision functions and literals throughout). ``casadi_int``: CasADi's integer type.
    ``formulation``: see :data:`FORMULATIONS`. ``cc``/``cflags``: host compiler and flags
    (defaults: ``$NNBS_CC`` or ``cc``; ``$NNBS_CFLAGS`` or :data:`DEFAULT_CFLAGS`)."""

    real: str = "double"
    casadi_int: str = "int"
    formulation: str = "chains"
    cc: str = field(default_factory=lambda: os.environ.get("NNBS_CC", "cc"))
    cflags: tuple[str, ...] = field(default_factory=_env_cflags)

    def __post_init__(self) -> None:
        if self.real not in REALS:
            raise ValueError(f"CodegenOptions.real = {self.real!r}: must be one of {REALS}")
        if self.formulation not in FORMULATIONS:
            raise ValueError(f"CodegenOptions.formulation = {self.formulation!r}: must be one of {FORMULATIONS}")
        if not self.casadi_int.replace(" ", "").replace("_", "").isalnum():
            raise ValueError(f"CodegenOptions.casadi_int = {self.casadi_int!r}: must be a C integer type")
        object.__setattr__(self, "cflags", tuple(self.cflags))
