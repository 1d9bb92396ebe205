"""Compile generated sources: a host shared library (skipped when unchanged) and small programs
around a controller step (harnesses), through :func:`nnbs.codegen.native.run_compiler`."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

from .generate import check_name, source_files
from .native import CompilerOptions, run_compiler
from .options import CodegenOptions

__all__ = ["CStep", "build", "compile_program", "compile_step_program", "harness_defines"]

#: Sizes of the nnbs C API that a harness reads as ``NNBS_<K>``.
SIZES = ("NX", "NR", "NU", "NW")


def build(src_dir, name: str, build_dir=None, options: CodegenOptions | None = None) -> Path:
    """Compile controller ``name``'s sources into a host shared library.

    Parameters
    ----------
    src_dir : str or Path
        Folder of ``nnbs_<name>*.c/.h`` (from :func:`nnbs.codegen.generate.generate`).
    name : str
        Controller name.
    build_dir : str or Path, optional
        Folder of the library (default ``src_dir``).
    options : CodegenOptions, optional
        Its ``compiler`` is used, with ``-fPIC -shared -lm``; any warning fails.

    Returns
    -------
    Path
        ``build_dir/libnnbs_<name>.so``; the build is skipped when sources, headers and command
        are unchanged (stamp cache of :func:`~nnbs.codegen.native.run_compiler`).
    """
    options = options or CodegenOptions()
    src_dir = Path(src_dir)
    lib = Path(build_dir or src_dir) / f"libnnbs_{check_name(name)}.so"
    sources = [src_dir / f for f in source_files(name)]
    headers = sorted(src_dir.glob(f"nnbs_{name}*.h"))
    return run_compiler(options.compiler, ["-fPIC", "-shared", "-I", src_dir, *sources, "-lm"], lib,
                        inputs=sources + headers)


def harness_defines(header: str, prefix: str, sizes: Mapping[str, int] | None = None) -> tuple[str, ...]:
    """The ``-D`` flags that point a generic C harness (``templates/bench.c``, the firmware's
    ``main.c``, the test harnesses) at a step with the nnbs C API (README, Embedded C).

    Parameters
    ----------
    header : str
        Header to include, e.g. ``"nnbs_quadrotor.h"`` (``NNBS_HEADER``).
    prefix : str
        Prefix of the step's symbols: ``NNBS_STATE``, ``NNBS_INIT``, ``NNBS_STEP`` are
        ``<prefix>_state``, ``<prefix>_init``, ``<prefix>_step``.
    sizes : mapping, optional
        ``{"NX": n, "NR": n, "NU": n, "NW": n}`` as numbers; default: the header's macros
        ``<PREFIX>_NX`` ... (upper-case prefix).

    Returns
    -------
    tuple of str
    """
    values = {k: str(sizes[k]) for k in SIZES} if sizes else {k: f"{prefix.upper()}_{k}" for k in SIZES}
    return (f'-DNNBS_HEADER="{header}"', f"-DNNBS_STATE={prefix}_state", f"-DNNBS_INIT={prefix}_init",
            f"-DNNBS_STEP={prefix}_step", *(f"-DNNBS_{k}={v}" for k, v in values.items()))


@dataclass(frozen=True)
class CStep:
    """The C of one controller step as a harness sees it. A generated controller is
    :meth:`generated`; a hand-written one is described by its owner.

    Parameters
    ----------
    sources : tuple of Path
        Its C files.
    include : Path
        Folder of its header.
    defines : tuple of str
        The ``-D`` flags of :func:`harness_defines` that point a harness at it.
    prefix : str
        Prefix of its own symbols, e.g. ``nnbs_quadrotor_``.
    """

    sources: tuple[Path, ...]
    include: Path
    defines: tuple[str, ...]
    prefix: str

    @classmethod
    def generated(cls, src_dir, name: str) -> "CStep":
        """Controller ``name`` generated into ``src_dir``.

        Parameters
        ----------
        src_dir : str or Path
        name : str

        Returns
        -------
        CStep
        """
        src_dir = Path(src_dir)
        return cls(tuple(src_dir / f for f in source_files(check_name(name))), src_dir,
                   harness_defines(f"nnbs_{name}.h", f"nnbs_{name}"), f"nnbs_{name}_")


def compile_program(programs: Sequence, src_dir, name: str, output, compiler: CompilerOptions | None = None,
                    extra_flags: Sequence[str] = ()) -> Path:
    """:func:`compile_step_program` for controller ``name`` generated into ``src_dir``.

    Parameters
    ----------
    programs : sequence of Path
        The harness's C files.
    src_dir : str or Path
        Folder of the controller's sources.
    name : str
        Controller name.
    output : str or Path
        The executable.
    compiler : CompilerOptions, optional
    extra_flags : sequence of str

    Returns
    -------
    Path
        ``output``.
    """
    return compile_step_program(programs, CStep.generated(src_dir, name), output, compiler, extra_flags)


def compile_step_program(programs: Sequence, step: CStep, output, compiler: CompilerOptions | None = None,
                         extra_flags: Sequence[str] = ()) -> Path:
    """Link C programs with a step's sources into a host executable.

    Parameters
    ----------
    programs : sequence of Path
        The harness's C files.
    step : CStep
        The step they call (its ``defines`` and include folder are passed).
    output : str or Path
        The executable.
    compiler : CompilerOptions, optional
        Default :class:`~nnbs.codegen.native.CompilerOptions` (``$NNBS_CC``, ``$NNBS_CFLAGS``).
    extra_flags : sequence of str
        Flags after the compiler's own (e.g. ``-I`` of a golden-data header).

    Returns
    -------
    Path
        ``output``.
    """
    return run_compiler(compiler or CompilerOptions(),
                        [*extra_flags, *step.defines, "-I", step.include, *programs, *step.sources, "-lm"],
                        output)
