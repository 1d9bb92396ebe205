"""Bounds on the size of a run, checked before any work (pure Python: no CasADi, no numpy).

The scenario validator and the ``nnbs`` command line check these, and so can a ``Problem``: a
run refused here would otherwise allocate for minutes (``T = 1e9``, ``Ts = 1e-300``), hang
building expressions (100 000 nodes) or fail deep in CasADi (a 300-character name).
"""
from __future__ import annotations

import math
import re

__all__ = ["MAX_SAMPLES", "MAX_OUTPUT_BYTES", "OUTPUT_COPIES", "MAX_NODES", "MAX_INPUT_DIM",
           "MAX_NAME_LENGTH", "C_IDENTIFIER", "MAX_STEPS_PER_OUTPUT", "MAX_INTEGRATOR_STEPS",
           "MAX_SOAK_SECONDS", "MAX_VERIFY_POINTS", "output_bytes", "run_size_problem",
           "integrator_work_problem", "format_bytes"]

#: Default bound on the samples of one run (``T / Ts`` sampled, ``T / output_dt`` continuous):
#: 10 M samples of the quadrotor (36 output rows) take about 12 GB of outputs in memory, half of
#: a 24 GiB machine. Configurable per command with ``--max-samples``.
MAX_SAMPLES = 10_000_000
#: Bound on the memory a run's outputs take (bytes), whatever ``--max-samples`` says.
MAX_OUTPUT_BYTES = 16 << 30
#: Copies of the per-sample outputs alive at once while a run is assembled (the CasADi result,
#: its numpy conversion, the result arrays, the saved trajectory), 8-byte floats each.
OUTPUT_COPIES = 4
#: Most Gaussian nodes of one RBF step (``nodes``, or ``nodes ** dim`` on a grid).
MAX_NODES = 1000
#: Largest NN input dimension of one step (the grid dimension).
MAX_INPUT_DIM = 8
#: Longest name (scenario, controller, chain): it prefixes C identifiers (C99 guarantees 63
#: significant characters) and file names (255 bytes on common file systems).
MAX_NAME_LENGTH = 64
#: A name that can prefix C identifiers.
C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: Most CVODES steps per output interval (``continuous.max_steps``).
MAX_STEPS_PER_OUTPUT = 1_000_000
#: Most CVODES steps a continuous run may take in all (output intervals x ``max_steps``).
MAX_INTEGRATOR_STEPS = 10_000_000_000
#: Longest soak of ``nnbs check-faults`` (simulated s; it runs in segments of bounded size).
MAX_SOAK_SECONDS = 1e6
#: Most random points of ``nnbs verify``.
MAX_VERIFY_POINTS = 10_000_000


def output_bytes(samples: float, rows: int) -> float:
    """Bytes of per-sample outputs a run of ``samples`` samples with ``rows`` output rows holds."""
    return samples * rows * 8.0 * OUTPUT_COPIES


def format_bytes(n: float) -> str:
    """``n`` bytes as a short text (``12 GB``)."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} TB"  # pragma: no cover


def _count(n: float) -> str:
    """A sample count: digits up to a billion, then ``1e+12`` style."""
    return f"{n:.0f}" if n < 1e9 else f"{n:.3g}"


def run_size_problem(T: float, dt: float, rows: int, max_samples: int = MAX_SAMPLES) -> str | None:
    """Why a run over ``T`` s on a grid of ``dt`` s with ``rows`` output rows is too large, or
    None when it fits: ``T / dt`` against ``max_samples`` and its outputs against
    :data:`MAX_OUTPUT_BYTES`."""
    samples = T / dt if dt > 0 else math.inf
    if not math.isfinite(samples) or samples > max_samples:
        return (f"T / Ts = {T:g} / {dt:g} = {_count(samples)} samples per run, more than the limit "
                f"of {max_samples} (--max-samples)")
    size = output_bytes(samples, rows)
    if size > MAX_OUTPUT_BYTES:
        return (f"{_count(samples)} samples of {rows} outputs take about {format_bytes(size)}, more "
                f"than the limit of {format_bytes(MAX_OUTPUT_BYTES)}")
    return None


def integrator_work_problem(T: float, output_dt: float, max_steps: int) -> str | None:
    """Why a continuous run over ``T`` s with outputs every ``output_dt`` s and at most
    ``max_steps`` integrator steps per output interval may take too much work, or None."""
    work = T / output_dt * max_steps
    if work > MAX_INTEGRATOR_STEPS:
        return (f"allows T / output_dt x max_steps = {work:.3g} integrator steps per run, more than "
                f"the limit of {MAX_INTEGRATOR_STEPS:.3g}; lower max_steps or T, or raise output_dt")
    return None
