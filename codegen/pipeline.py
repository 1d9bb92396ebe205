"""The three steps in one call: generate the C sources of a controller, build them, load them."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .binding import CompiledController, load
from .build import build
from .generate import generate
from .options import CodegenOptions

__all__ = ["build_and_load"]


def build_and_load(controller, Ts: float, w0: np.ndarray, name: str, work_dir,
                   options: CodegenOptions | None = None) -> CompiledController:
    """Generate controller ``name`` (sample time ``Ts`` s, initial weights ``w0`` (nw,)) into
    ``work_dir/name/``, build it there (skipped when unchanged) and load it."""
    src = Path(work_dir) / name
    generate(controller, Ts, w0, name, src, options)
    return load(build(src, name, options=options), name)
