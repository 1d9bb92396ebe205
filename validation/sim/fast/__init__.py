"""The compiled fast path of the sampled-data loop (CasADi C of one sample plus a C driver) and its
batch API: :mod:`.cache` (compile and cache), :mod:`.library` (the ctypes library and its output
buffers), :mod:`.horizon` (runs and batches), :mod:`.metrics` (metrics-only runs)."""
from .horizon import CompiledHorizon, CompileOptions, compile_horizon, simulate_batch, simulate_fast

__all__ = ["CompiledHorizon", "CompileOptions", "compile_horizon", "simulate_batch", "simulate_fast"]
