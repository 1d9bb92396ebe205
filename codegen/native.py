"""The one home of C on the host: compiler options, the compiler run (with a stamp cache), its
error, and a shared library loaded through ``ctypes``.

Every C compile of nnbs goes through :func:`run_compiler`: the controller library
(:func:`nnbs.codegen.build.build`), harness programs, the cross-compiled objects and the
firmware (with a target's :class:`CompilerOptions`), the QEMU plugin and the fast path's loop
library (``nnbs.sim.fast``). Every library nnbs loads is a :class:`SharedLibrary`.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import subprocess
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from .files import write_text_atomic

__all__ = ["DEFAULT_CFLAGS", "CompilerOptions", "BuildError", "run_compiler", "SharedLibrary"]

#: Host compiler flags; ``NNBS_CFLAGS`` in the environment replaces them.
DEFAULT_CFLAGS = "-std=c99 -O2 -Wall -Wextra -Werror -pedantic"


def _env_cc() -> str:
    return os.environ.get("NNBS_CC", "cc")


def _env_flags() -> tuple[str, ...]:
    return tuple(shlex.split(os.environ.get("NNBS_CFLAGS", DEFAULT_CFLAGS)))


@dataclass(frozen=True)
class CompilerOptions:
    """A C compiler and the flags it always gets.

    Parameters
    ----------
    cc : str
        Compiler command (default: ``$NNBS_CC``, else ``cc``).
    flags : tuple of str
        Flags placed before every other argument (default: ``$NNBS_CFLAGS`` split as a shell
        would, else :data:`DEFAULT_CFLAGS`).
    """

    cc: str = field(default_factory=_env_cc)
    flags: tuple[str, ...] = field(default_factory=_env_flags)

    def __post_init__(self) -> None:
        if not isinstance(self.cc, str) or not self.cc:
            raise ValueError(f"CompilerOptions.cc = {self.cc!r}: must name a compiler")
        object.__setattr__(self, "flags", tuple(str(f) for f in self.flags))

    def command(self, args: Sequence[Any], output: Path) -> list[str]:
        """The command line ``cc flags args -o output``.

        Parameters
        ----------
        args : sequence of str or Path
        output : Path

        Returns
        -------
        list of str
        """
        return [self.cc, *self.flags, *map(str, args), "-o", str(output)]


class BuildError(RuntimeError):
    """A compiler run failed or warned.

    Parameters
    ----------
    command : list of str
        The command that ran.
    output : str
        What the compiler printed (stdout, then stderr).
    """

    def __init__(self, command: list[str], output: str) -> None:
        super().__init__(f"{' '.join(command)}\n{output}")
        self.command, self.output = command, output


def _stamp(command: list[str], inputs: Sequence[Path]) -> str:
    """SHA-256 of the command and of every input file (name and bytes)."""
    digest = hashlib.sha256("\0".join(command).encode())
    for path in inputs:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def run_compiler(compiler: CompilerOptions, args: Sequence[Any], output, *,
                 inputs: Sequence[Path] | None = None) -> Path:
    """Run ``compiler.cc compiler.flags args -o output``; any failure or any output on stderr
    (a warning) raises :class:`BuildError`.

    Parameters
    ----------
    compiler : CompilerOptions
        The compiler and its flags (a target's for a cross-compile).
    args : sequence of str or Path
        Everything between the flags and ``-o``: options, sources, libraries.
    output : str or Path
        The file the compiler writes (its folder is created).
    inputs : sequence of Path, optional
        The files ``output`` depends on (sources and headers). Given, the run is cached: skipped
        when ``output`` exists and its stamp ``<output>.sha256`` (SHA-256 of the command and of
        every input's name and bytes) matches; otherwise the compiler writes a temporary file
        beside ``output`` that is then renamed over it (a process that has the old library
        loaded keeps it intact), and the stamp is written last.

    Returns
    -------
    Path
        ``output``.
    """
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    command = compiler.command(args, output)
    if inputs is None:
        _run(command)
        return output
    stamp_file = output.with_name(output.name + ".sha256")
    stamp = _stamp(command, [Path(p) for p in inputs])
    if output.exists() and stamp_file.exists() and stamp_file.read_text() == stamp:
        return output
    tmp = output.with_name(f".{output.name}.{os.getpid()}.tmp")
    try:
        _run(compiler.command(args, tmp))
        os.replace(tmp, output)
    finally:
        tmp.unlink(missing_ok=True)
    write_text_atomic(stamp_file, stamp)
    return output


def _run(command: list[str]) -> None:
    """The one place nnbs starts a C compiler."""
    try:
        proc = subprocess.run(command, capture_output=True, text=True)
    except FileNotFoundError:
        raise BuildError(command, f"{command[0]}: not found on PATH (CompilerOptions.cc; "
                                  "$NNBS_CC for the host compiler)") from None
    if proc.returncode != 0 or proc.stderr.strip():
        raise BuildError(command, proc.stdout + proc.stderr)


def _dlclose(handle: int) -> None:
    ctypes.CDLL(None).dlclose(ctypes.c_void_p(handle))


class SharedLibrary:
    """A shared library loaded through ``ctypes``; :meth:`function` binds a symbol with its
    signature. The library is released (``dlclose``) by :meth:`close` or when this object is
    garbage-collected: keep it alive as long as its functions are used.

    Parameters
    ----------
    path : str or Path
        The library file.
    """

    def __init__(self, path) -> None:
        self.path = Path(path).resolve()
        self._cdll = ctypes.CDLL(str(self.path))
        self._finalizer = weakref.finalize(self, _dlclose, self._cdll._handle)

    def function(self, name: str, argtypes: Sequence[Any], restype: Any) -> Any:
        """The C function ``name`` with its signature set.

        Parameters
        ----------
        name : str
            The symbol.
        argtypes : sequence of ctypes types
        restype : ctypes type or None

        Returns
        -------
        ctypes function pointer
        """
        fn = getattr(self._cdll, name)
        fn.argtypes, fn.restype = list(argtypes), restype
        return fn

    def close(self) -> None:
        """Release the library (idempotent); its functions must not be called afterwards."""
        self._finalizer()

    def __enter__(self) -> "SharedLibrary":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
