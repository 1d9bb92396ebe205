"""Compile generated sources: a host shared library (cached by a hash stamp) and small programs."""
from __future__ import annotations

import hashlib
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path

from .generate import check_name, source_files
from .options import CodegenOptions

__all__ = ["BuildError", "CStep", "run_compiler", "build", "compile_program", "compile_step_program",
           "harness_defines"]


class BuildError(RuntimeError):
    """A compiler run failed; the message holds the command and its output."""


def run_compiler(cmd: list[str]) -> None:
    """Run the compiler command ``cmd``; any failure or any output on stderr (a warning) raises
    :class:`BuildError` with the command and its output."""
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or proc.stderr.strip():
        raise BuildError(f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")


def _stamp(paths: list[Path], cmd: list[str]) -> str:
    """sha256 of the command and of every input file (name and bytes)."""
    h = hashlib.sha256("\0".join(cmd).encode())
    for p in paths:
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def build(src_dir, name: str, build_dir=None, options: CodegenOptions | None = None) -> Path:
    """Compile ``nnbs_<name>*.c`` of ``src_dir`` into ``build_dir/libnnbs_<name>.so`` with
    ``options.cc``/``options.cflags`` (+ ``-fPIC -shared -lm``); any compiler warning fails.
    The build is skipped when sources, headers and command are unchanged (``.sha256`` stamp)."""
    options = options or CodegenOptions()
    src_dir = Path(src_dir)
    build_dir = Path(build_dir or src_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    lib = build_dir / f"libnnbs_{check_name(name)}.so"
    sources = [src_dir / f for f in source_files(name)]
    inputs = sources + sorted(src_dir.glob(f"nnbs_{name}*.h"))
    cmd = [options.cc, *options.cflags, "-fPIC", "-shared", "-I", str(src_dir), *map(str, sources), "-lm"]
    stamp_file = lib.with_suffix(".sha256")
    stamp = _stamp(inputs, cmd)
    if lib.exists() and stamp_file.exists() and stamp_file.read_text() == stamp:
        return lib
    tmp = lib.with_name(f".{lib.name}.{os.getpid()}.tmp")
    run_compiler(cmd + ["-o", str(tmp)])
    os.replace(tmp, lib)          # atomic: a loaded old library stays mapped intact
    stamp_file.write_text(stamp)
    return lib


def harness_defines(name: str) -> list[str]:
    """``-D`` flags that point a generic C harness at controller ``name``: ``NNBS_HEADER``,
    ``NNBS_STATE``, ``NNBS_INIT``, ``NNBS_STEP``, ``NNBS_NX/NR/NU/NW``."""
    upper = check_name(name).upper()
    return [f'-DNNBS_HEADER="nnbs_{name}.h"', f"-DNNBS_STATE=nnbs_{name}_state",
            f"-DNNBS_INIT=nnbs_{name}_init", f"-DNNBS_STEP=nnbs_{name}_step",
            *(f"-DNNBS_{k}=NNBS_{upper}_{k}" for k in ("NX", "NR", "NU", "NW"))]


@dataclass(frozen=True)
class CStep:
    """The C of one controller step as a harness sees it: ``sources`` (C files), ``include``
    (folder of its header), ``defines`` (the ``-D`` flags of :func:`harness_defines`' form that
    point a harness at it) and ``prefix`` (prefix of its own symbols, e.g. ``nnbs_quadrotor_``).
    A generated controller is :meth:`generated`; a hand-written one is described by its owner."""

    sources: tuple[Path, ...]
    include: Path
    defines: tuple[str, ...]
    prefix: str

    @classmethod
    def generated(cls, src_dir, name: str) -> "CStep":
        """Controller ``name`` generated into ``src_dir``."""
        src_dir = Path(src_dir)
        return cls(tuple(src_dir / f for f in source_files(check_name(name))), src_dir,
                   tuple(harness_defines(name)), f"nnbs_{name}_")


def compile_program(programs: list, src_dir, name: str, output, options: CodegenOptions | None = None,
                    extra_flags: tuple[str, ...] = ()) -> Path:
    """Link the C files ``programs`` with controller ``name``'s sources of ``src_dir`` into the
    host executable ``output`` (flags: ``options.cflags``, :func:`harness_defines`, ``extra_flags``)."""
    return compile_step_program(programs, CStep.generated(src_dir, name), output, options, extra_flags)


def compile_step_program(programs: list, step: CStep, output, options: CodegenOptions | None = None,
                         extra_flags: tuple[str, ...] = ()) -> Path:
    """Link the C files ``programs`` with ``step``'s sources into the host executable ``output``
    (flags: ``options.cflags``, ``extra_flags``, ``step.defines``)."""
    options = options or CodegenOptions()
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    run_compiler([options.cc, *options.cflags, *extra_flags, *step.defines, "-I", str(step.include),
          *map(str, programs), *map(str, step.sources), "-lm", "-o", str(output)])
    return output
