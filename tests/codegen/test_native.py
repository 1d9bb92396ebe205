"""nnbs.codegen.native: the one compiler run (warnings fail with the compiler's message, the
stamp cache skips an unchanged build and redoes a changed one, a failed build leaves the old
output intact) and the ctypes loader (signatures set, the library unmapped when released)."""
from __future__ import annotations

import ctypes
import os
import shutil
from pathlib import Path

import pytest

from nnbs.codegen.native import BuildError, CompilerOptions, SharedLibrary, run_compiler

PROBE = Path(__file__).resolve().parents[1] / "c" / "probe.c"
STRICT = CompilerOptions("cc", ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic"))


def _library(tmp_path: Path, *flags: str, compiler: CompilerOptions = STRICT) -> Path:
    return run_compiler(compiler, [*flags, "-shared", "-fPIC", PROBE], tmp_path / "libprobe.so",
                        inputs=[PROBE])


def _mapped(path: Path) -> bool:
    return str(path.resolve()) in Path("/proc/self/maps").read_text()


def test_a_warning_fails_with_the_command_and_the_compilers_message(tmp_path):
    with pytest.raises(BuildError) as info:
        run_compiler(STRICT, ["-DNNBS_PROBE_WARN", "-c", PROBE], tmp_path / "probe.o")
    assert "unused" in info.value.output and info.value.command[0] == "cc"
    assert "-DNNBS_PROBE_WARN" in str(info.value) and "unused" in str(info.value)


def test_stamp_cache_skips_an_unchanged_build_and_redoes_a_changed_command(tmp_path):
    lib = _library(tmp_path)
    stamp = lib.with_name(lib.name + ".sha256")
    first = (lib.stat().st_mtime_ns, stamp.read_text())
    assert (_library(tmp_path).stat().st_mtime_ns, stamp.read_text()) == first       # skipped
    _library(tmp_path, "-DNNBS_PROBE_OFFSET=1")                                         # command changed
    assert stamp.read_text() != first[1]
    with SharedLibrary(lib) as so:
        assert so.function("nnbs_probe_axpy", [ctypes.c_double] * 3, ctypes.c_double)(2.0, 3.0, 1.0) == 8.0


def test_a_failed_build_leaves_the_previous_output_and_no_temporary(tmp_path):
    lib = _library(tmp_path)
    before = lib.read_bytes()
    with pytest.raises(BuildError):
        _library(tmp_path, "-DNNBS_PROBE_WARN")
    assert lib.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["libprobe.so", "libprobe.so.sha256"]


def test_a_missing_compiler_is_a_build_error_naming_it(tmp_path):
    with pytest.raises(BuildError, match="nnbs-no-such-cc: not found on PATH"):
        _library(tmp_path, compiler=CompilerOptions("nnbs-no-such-cc", ()))
    with pytest.raises(ValueError, match="CompilerOptions.cc"):
        CompilerOptions("", ())


def test_environment_sets_the_default_compiler_and_flags(monkeypatch):
    monkeypatch.setenv("NNBS_CC", "clang")
    monkeypatch.setenv("NNBS_CFLAGS", "-O1 -DX='a b'")
    assert CompilerOptions() == CompilerOptions("clang", ("-O1", "-DX=a b"))


def test_shared_library_is_released_when_closed_or_collected(tmp_path):
    lib = _library(tmp_path)
    copy = Path(shutil.copy(lib, tmp_path / "libprobe2.so"))
    so = SharedLibrary(lib)
    fn = so.function("nnbs_probe_axpy", [ctypes.c_double] * 3, ctypes.c_double)
    assert fn.restype is ctypes.c_double and fn(1.0, 2.0, 3.0) == 5.0 and _mapped(lib)
    so.close()
    assert not _mapped(lib)
    so.close()                                          # idempotent
    other = SharedLibrary(copy)
    assert _mapped(copy)
    del other
    assert not _mapped(copy)
    assert os.path.exists(copy)
