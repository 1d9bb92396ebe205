"""Embedded C for the nnbs controller: generate (CasADi + the C API wrapper of the README, Embedded C), build, load, targets.

Knows nothing about simulation: it takes a symbolic :class:`nnbs.symbolic.Controller`, a sample time
and initial weights. Generate, build and load are separate steps, each callable alone.
"""
from .binding import CompiledController, StepError, load
from .build import BuildError, CStep, build, compile_program, harness_defines
from .generate import check_name, generate, source_files
from .options import DEFAULT_CFLAGS, CodegenOptions
from .pipeline import build_and_load
from .targets import TARGETS, SizeReport, ToolchainMissing, cross_compile, format_size_table, step_time_ns

__all__ = ["CodegenOptions", "DEFAULT_CFLAGS", "generate", "check_name", "source_files", "build",
           "BuildError", "CStep", "compile_program", "harness_defines", "load", "CompiledController",
           "StepError", "build_and_load", "TARGETS", "SizeReport", "ToolchainMissing", "cross_compile",
           "step_time_ns", "format_size_table"]
