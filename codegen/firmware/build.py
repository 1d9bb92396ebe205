"""Build the processor-in-the-loop firmware for QEMU's ``mps2-an386`` (Cortex-M4F) and measure it.

:func:`build_firmware` links a controller step, unchanged, into a small firmware (``startup.S``:
vector table, FPU enable, any fault -> non-zero exit; ``mps2_an386.ld``; ``main.c``: the exchange
loop; ``-ffunction-sections -fdata-sections -Wl,--gc-sections``) and reports its linked sizes per
origin from the link map; :func:`build_plugin` compiles the QEMU plugin that counts guest
instructions per step. Every compile goes through :func:`nnbs.codegen.native.run_compiler`.
README: "Processor in the loop".
"""
from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from ..build import CStep, harness_defines
from ..native import CompilerOptions, run_compiler
from ..targets import TARGETS, target_tool

__all__ = ["FIRMWARE_DIR", "PAINT", "TARGET", "LinkedSizes", "Firmware", "firmware_flags", "build_firmware",
           "controller_firmware", "stub_firmware", "build_plugin"]

#: Folder of the firmware sources (startup, linker script, main loop, stub, QEMU plugin).
FIRMWARE_DIR = Path(__file__).parent
#: Word painted over the stack at reset (``startup.S``); the high-water scan looks for it.
PAINT = 0xA5A5A5A5
#: The :data:`nnbs.codegen.targets.TARGETS` entry whose toolchain builds the firmware.
TARGET = "cortex-m4"


@dataclass(frozen=True)
class LinkedSizes:
    """Bytes of the linked firmware per origin (from the link map).

    Parameters
    ----------
    by_origin : dict of str to (int, int, int)
        ``{origin: (text, data, bss)}`` with origins "controller" (the objects of the step's
        sources: the do-nothing stub in the bare firmware), "libm", "libc", "libgcc", "firmware"
        (startup, main loop, its static controller state); ``text`` includes read-only data and
        the vector table; the stack region is not counted.
    """

    by_origin: dict[str, tuple[int, int, int]]

    def total(self) -> tuple[int, int, int]:
        """Bytes over every origin.

        Returns
        -------
        (int, int, int)
            ``(text, data, bss)``.
        """
        return tuple(sum(v[k] for v in self.by_origin.values()) for k in range(3))

    def of(self, origin: str) -> tuple[int, int, int]:
        """Bytes of one origin.

        Parameters
        ----------
        origin : str
            A key of ``by_origin``.

        Returns
        -------
        (int, int, int)
            ``(text, data, bss)``; zeros when absent.
        """
        return self.by_origin.get(origin, (0, 0, 0))


@dataclass(frozen=True)
class Firmware:
    """A linked firmware.

    Parameters
    ----------
    elf : Path
        The image QEMU boots.
    marker_begin, marker_end : int
        Addresses of the first instructions of ``pil_mark_begin`` / ``pil_mark_end``.
    sizes : LinkedSizes
    opt : str
        Optimisation flag it was built with ("Os" or "O2").
    """

    elf: Path
    marker_begin: int
    marker_end: int
    sizes: LinkedSizes
    opt: str


def firmware_flags(opt: str = "Os") -> list[str]:
    """Compiler flags of the firmware.

    Parameters
    ----------
    opt : str
        "Os" or "O2".

    Returns
    -------
    list of str
        The ``cortex-m4`` flags of :data:`nnbs.codegen.targets.TARGETS` with ``-O<opt>`` instead
        of ``-Os`` and without ``-fstack-usage``, plus section flags.
    """
    if opt not in ("Os", "O2"):
        raise ValueError(f"opt = {opt!r}: must be 'Os' or 'O2'")
    flags = [f for f in TARGETS[TARGET].flags if f not in ("-Os", "-fstack-usage")]
    return flags + [f"-{opt}", "-ffunction-sections", "-fdata-sections"]


_MAP_ENTRY = re.compile(r"^ (\.[\w.$]+|COMMON)(?:[ \t]*\n[ \t]+|[ \t]+)0x([0-9a-f]+)[ \t]+0x([0-9a-f]+)"
                        r"[ \t]+(\S+)$", re.M)
_KIND = (("text", (".text", ".rodata", ".isr_vector", ".ARM.exidx", ".ARM.extab", ".glue", ".vfp11",
                   ".v4_bx", ".iplt")), ("data", (".data",)), ("bss", (".bss", "COMMON")))


def _map_sizes(map_text: str, controller_objects: set[str]) -> LinkedSizes:
    """Sizes per origin of the input sections kept in a GNU ld map file."""
    kept = map_text.split("Linker script and memory map", 1)[-1]
    sizes: dict[str, list[int]] = {}
    for name, _addr, size, origin_file in _MAP_ENTRY.findall(kept):
        kind = next((k for k, prefixes in _KIND if name.startswith(prefixes)), None)
        if kind is None or int(size, 16) == 0:
            continue
        archive = re.match(r".*/lib(m|c|gcc|c_nano|nosys)\.a\(", origin_file)
        origin = (f"lib{archive.group(1)}" if archive else
                  "controller" if Path(origin_file).name in controller_objects else "firmware")
        sizes.setdefault(origin, [0, 0, 0])[("text", "data", "bss").index(kind)] += int(size, 16)
    return LinkedSizes({k: tuple(v) for k, v in sorted(sizes.items())})


def build_firmware(step: CStep, build_dir, opt: str = "Os", extra_defines: Sequence[str] = ()) -> Firmware:
    """Compile a step's sources (unchanged) and the firmware of this package with
    :func:`firmware_flags`, and link them for ``mps2-an386`` with ``--gc-sections``; any warning
    fails (:class:`nnbs.codegen.native.BuildError`).

    Parameters
    ----------
    step : CStep
        The controller step; its ``defines`` are the ``NNBS_*`` macros of ``main.c``.
    build_dir : str or Path
        Folder of the objects, ``firmware.elf`` and ``firmware.map``.
    opt : str
        "Os" or "O2".
    extra_defines : sequence of str
        More ``-D...`` flags.

    Returns
    -------
    Firmware
    """
    cc = target_tool(TARGET, "gcc")
    build_dir = Path(build_dir)
    includes = dict.fromkeys([Path(step.include), FIRMWARE_DIR])
    compiler = CompilerOptions(cc, (*firmware_flags(opt), f"-DPIL_PAINT={PAINT:#x}", *step.defines,
                                    *extra_defines, *(f"-I{d}" for d in includes)))
    controller = [Path(src) for src in step.sources]
    objects = [run_compiler(compiler, ["-c", src], build_dir / (src.stem + ".o"))
               for src in [FIRMWARE_DIR / "startup.S", FIRMWARE_DIR / "main.c", *controller]]
    elf, map_file = build_dir / "firmware.elf", build_dir / "firmware.map"
    run_compiler(CompilerOptions(cc, firmware_flags(opt)),
                 ["-nostartfiles", "-T", FIRMWARE_DIR / "mps2_an386.ld", "-Wl,--gc-sections",
                  f"-Wl,-Map={map_file}", *objects, "-lm"], elf)
    symbols = {}
    for line in subprocess.run([target_tool(TARGET, "nm"), str(elf)], capture_output=True, text=True,
                               check=True).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            symbols[parts[2]] = int(parts[0], 16) & ~1
    return Firmware(elf, symbols["pil_mark_begin"], symbols["pil_mark_end"],
                    _map_sizes(map_file.read_text(), {src.stem + ".o" for src in controller}), opt)


def controller_firmware(src_dir, name: str, build_dir, opt: str = "Os",
                        test_defines: tuple[str, ...] = ()) -> Firmware:
    """:func:`build_firmware` for a generated controller.

    Parameters
    ----------
    src_dir : str or Path
        Folder of its sources.
    name : str
        Controller name.
    build_dir : str or Path
    opt : str
        "Os" or "O2".
    test_defines : tuple of str
        ``PIL_CORRUPT_WEIGHT=k``, ``PIL_FAULT_AT=n`` or ``PIL_HANG_AT=n`` (see ``main.c``; tests).

    Returns
    -------
    Firmware
    """
    return build_firmware(CStep.generated(src_dir, name), build_dir, opt, [f"-D{d}" for d in test_defines])


def stub_firmware(build_dir, real: str, nx: int, nr: int, nu: int, opt: str = "Os") -> Firmware:
    """The same firmware with the do-nothing controller of ``pil_stub.h`` (the size baseline).

    Parameters
    ----------
    build_dir : str or Path
    real : str
        "float" or "double".
    nx, nr, nu : int
        The controller's sizes.
    opt : str
        "Os" or "O2".

    Returns
    -------
    Firmware
    """
    stub = CStep((FIRMWARE_DIR / "pil_stub.c",), FIRMWARE_DIR,
                 harness_defines("pil_stub.h", "pil_stub", {"NX": nx, "NR": nr, "NU": nu, "NW": 1}),
                 "pil_stub_")
    return build_firmware(stub, build_dir, opt, [f"-DPIL_STUB_REAL={real}"])


def build_plugin(build_dir, compiler: CompilerOptions | None = None) -> Path:
    """Compile the QEMU plugin ``insn_count.c`` for the host.

    Parameters
    ----------
    build_dir : str or Path
    compiler : CompilerOptions, optional
        Default ``$NNBS_CC``, ``$NNBS_CFLAGS`` (``-shared -fPIC`` are added).

    Returns
    -------
    Path
        ``build_dir/libinsn_count.so``.
    """
    return run_compiler(compiler or CompilerOptions(), ["-shared", "-fPIC", FIRMWARE_DIR / "insn_count.c"],
                        Path(build_dir) / "libinsn_count.so")
