"""The compiled fast path of the sampled-data loop (CasADi C of one sample plus a C driver) and its batch API."""
from .horizon import CompiledHorizon, CompileOptions, compile_horizon, simulate_batch, simulate_fast

__all__ = ["CompiledHorizon", "CompileOptions", "compile_horizon", "simulate_batch", "simulate_fast"]
