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
    """Generate, build (skipped when unchanged) and load a controller.

    Parameters
    ----------
    controller : nnbs.symbolic.Controller
    Ts : float
        Sample time, s.
    w0 : ndarray (nw,)
        Initial weights.
    name : str
        Controller name.
    work_dir : str or Path
        The sources and the library go to ``work_dir/name/``.
    options : CodegenOptions, optional

    Returns
    -------
    CompiledController
    """
    src = Path(work_dir) / name
    generate(controller, Ts, w0, name, src, options)
    return load(build(src, name, options=options), name)
