"""Processor-in-the-loop firmware for an nnbs controller on QEMU's ``mps2-an386`` (Cortex-M4F).

Target-side pieces only (no simulation): :func:`build_firmware` links a controller, unchanged,
into a small firmware (``startup.S``: vector table, FPU enable, any fault -> non-zero exit;
``mps2_an386.ld``; ``main.c``: the exchange loop; ``-ffunction-sections -fdata-sections
-Wl,--gc-sections``) and reports its linked sizes per origin from the link map;
:func:`build_plugin` compiles the QEMU plugin that counts guest instructions per step;
:class:`PilSession` boots a firmware in ``qemu-system-arm`` and exchanges one sample at a time
over semihosting FIFOs (protocol: ``main.c``), with a timeout on every exchange so that a fault
or a hang ends in :class:`FirmwareError`, never a hang of the host. README: "Processor in the
loop".
"""
from __future__ import annotations

import os
import re
import select
import shutil
import signal
import struct
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..build import harness_defines, run_compiler
from ..generate import check_name, source_files
from ..targets import TARGETS, ToolchainMissing

__all__ = ["FIRMWARE_DIR", "QEMU", "MACHINE", "PAINT", "FirmwareError", "PilTimeout",
           "LinkedSizes", "Firmware", "InstructionCounts", "PilStats", "INSTRUCTIONS_PER_TICK", "firmware_flags",
           "build_firmware", "controller_firmware", "stub_firmware", "build_plugin", "PilSession",
           "qemu_missing"]

#: Folder of the firmware sources (startup, linker script, main loop, stub, QEMU plugin).
FIRMWARE_DIR = Path(__file__).parent
#: Emulator and board.
QEMU, MACHINE = "qemu-system-arm", "mps2-an386"
#: Word painted over the stack at reset (``startup.S``); the high-water scan looks for it.
PAINT = 0xA5A5A5A5
#: Protocol constants of ``main.c``.
_MAGIC, _VERSION, _CMD_STEP, _CMD_DONE = 0x53424E4E, 2, 1, 2
#: SysTick clock of the board (QEMU's mps2 SYSCLK, Hz); with ``-icount shift=0`` the virtual
#: clock advances 1 ns per instruction, so one tick is 1e9 / MPS2_SYSCLK_HZ = 40 instructions.
MPS2_SYSCLK_HZ = 25_000_000
INSTRUCTIONS_PER_TICK = 1e9 / MPS2_SYSCLK_HZ
#: Exit codes of ``main.c`` / ``pil_fault``.
_EXITS = {10: "could not open the semihosting FIFOs", 11: "protocol error",
          101: "NMI", 102: "HardFault", 103: "MemManage fault", 104: "BusFault",
          105: "UsageFault", 106: "unexpected exception"}


class FirmwareError(RuntimeError):
    """The firmware faulted, exited, broke the protocol or QEMU failed; the message says which
    and ends with QEMU's output."""


class PilTimeout(FirmwareError):
    """No reply from the firmware within the exchange timeout (a hang, or an emulator far too slow)."""


def qemu_missing() -> str | None:
    """Why a PIL run cannot start on this machine (a missing tool), or None."""
    for tool in (QEMU, TARGETS["cortex-m4"][0]):
        if shutil.which(tool) is None:
            return (f"{tool} not found: install Debian packages qemu-system-arm and "
                    f"gcc-arm-none-eabi libnewlib-arm-none-eabi")
    return None


@dataclass(frozen=True)
class LinkedSizes:
    """Bytes of the linked firmware per origin (from the link map): ``{origin: (text, data,
    bss)}`` with origins "controller" (the objects of the controller sources: the do-nothing
    stub in the bare firmware), "libm", "libc", "libgcc", "firmware" (startup, main loop, its
    static controller state); ``text`` includes read-only data and the vector table; the stack
    region is not counted."""

    by_origin: dict[str, tuple[int, int, int]]

    def total(self) -> tuple[int, int, int]:
        return tuple(sum(v[k] for v in self.by_origin.values()) for k in range(3))

    def of(self, origin: str) -> tuple[int, int, int]:
        return self.by_origin.get(origin, (0, 0, 0))


@dataclass(frozen=True)
class Firmware:
    """A linked firmware: ``elf`` path, first-instruction addresses of the two markers, ``sizes``."""

    elf: Path
    marker_begin: int
    marker_end: int
    sizes: LinkedSizes
    opt: str


def firmware_flags(opt: str = "Os") -> list[str]:
    """Compiler flags of the firmware: the ``cortex-m4`` flags of :data:`nnbs.codegen.targets.TARGETS`
    with ``-O<opt>`` instead of ``-Os`` and without ``-fstack-usage``, plus section flags."""
    if opt not in ("Os", "O2"):
        raise ValueError(f"opt = {opt!r}: must be 'Os' or 'O2'")
    flags = [f for f in TARGETS["cortex-m4"][1] if f not in ("-Os", "-fstack-usage")]
    return flags + [f"-{opt}", "-ffunction-sections", "-fdata-sections"]


def _tool(name: str) -> str:
    cc = TARGETS["cortex-m4"][0]
    path = shutil.which(cc[: -len("gcc")] + name)
    if path is None:
        raise ToolchainMissing(f"{cc[: -len('gcc')] + name} not found: install Debian packages "
                               "gcc-arm-none-eabi libnewlib-arm-none-eabi")
    return path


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


def build_firmware(controller_sources: list, include_dirs: list, defines: list[str], build_dir,
                   opt: str = "Os") -> Firmware:
    """Compile ``controller_sources`` (C files, unchanged) and the firmware of this package with
    :func:`firmware_flags` and ``defines`` (``-D...``: the ``NNBS_*`` macros of ``main.c``) and
    link them for ``mps2-an386`` with ``--gc-sections`` into ``build_dir/firmware.elf``; any
    warning fails (:class:`nnbs.codegen.build.BuildError`)."""
    cc = _tool("gcc")
    build_dir = Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    flags = firmware_flags(opt) + [f"-DPIL_PAINT={PAINT:#x}", *defines,
                                   *(f"-I{d}" for d in [*include_dirs, FIRMWARE_DIR])]
    controller = [Path(src) for src in controller_sources]
    objects = []
    for src in [FIRMWARE_DIR / "startup.S", FIRMWARE_DIR / "main.c", *controller]:
        obj = build_dir / (src.stem + ".o")
        run_compiler([cc, *flags, "-c", str(src), "-o", str(obj)])
        objects.append(obj)
    controller_objects = {src.stem + ".o" for src in controller}
    elf, map_file = build_dir / "firmware.elf", build_dir / "firmware.map"
    run_compiler([cc, *firmware_flags(opt), "-nostartfiles", "-T", str(FIRMWARE_DIR / "mps2_an386.ld"),
          "-Wl,--gc-sections", f"-Wl,-Map={map_file}", *map(str, objects), "-lm", "-o", str(elf)])
    symbols = {}
    for line in subprocess.run([_tool("nm"), str(elf)], capture_output=True, text=True,
                               check=True).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            symbols[parts[2]] = int(parts[0], 16) & ~1
    return Firmware(elf, symbols["pil_mark_begin"], symbols["pil_mark_end"],
                    _map_sizes(map_file.read_text(), controller_objects), opt)


def controller_firmware(src_dir, name: str, build_dir, opt: str = "Os",
                        test_defines: tuple[str, ...] = ()) -> Firmware:
    """:func:`build_firmware` for generated controller ``name`` in ``src_dir``. ``test_defines``:
    ``PIL_CORRUPT_WEIGHT=k``, ``PIL_FAULT_AT=n`` or ``PIL_HANG_AT=n`` (see ``main.c``; tests)."""
    src_dir = Path(src_dir)
    return build_firmware([src_dir / f for f in source_files(check_name(name))], [src_dir],
                          [*harness_defines(name), *(f"-D{d}" for d in test_defines)], build_dir, opt)


def stub_firmware(build_dir, real: str, nx: int, nr: int, nu: int, opt: str = "Os") -> Firmware:
    """The same firmware with the do-nothing controller of ``pil_stub.h`` (the size baseline)."""
    defines = ['-DNNBS_HEADER="pil_stub.h"', "-DNNBS_STATE=pil_stub_state", "-DNNBS_INIT=pil_stub_init",
               "-DNNBS_STEP=pil_stub_step", f"-DNNBS_NX={nx}", f"-DNNBS_NR={nr}", f"-DNNBS_NU={nu}",
               "-DNNBS_NW=1", f"-DPIL_STUB_REAL={real}"]
    return build_firmware([FIRMWARE_DIR / "pil_stub.c"], [], defines, build_dir, opt)


def build_plugin(build_dir, cc: str = "cc") -> Path:
    """Compile ``insn_count.c`` with the host compiler into ``build_dir/libinsn_count.so``."""
    out = Path(build_dir) / "libinsn_count.so"
    out.parent.mkdir(parents=True, exist_ok=True)
    run_compiler([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-shared", "-fPIC",
          str(FIRMWARE_DIR / "insn_count.c"), "-o", str(out)])
    return out


@dataclass(frozen=True)
class InstructionCounts:
    """Guest instructions per step (from the plugin): ``n`` steps, ``mean``, ``min``, ``max``."""

    n: int
    mean: float
    min: int
    max: int


@dataclass(frozen=True)
class PilStats:
    """End-of-run figures: ``steps`` served, ``stack_high_water`` (bytes of stack below main's
    frame ever written, i.e. by ``step`` and what it calls), ``state_size`` (bytes of the
    controller state), ``instructions`` (None when run without the plugin)."""

    steps: int
    stack_high_water: int
    state_size: int
    instructions: InstructionCounts | None


@dataclass
class PilSession:
    """One firmware running in QEMU, serving steps. Use as a context manager; ``step(x, r) ->
    (rc, u)``; ``finish()`` ends the run and returns :class:`PilStats`. ``timeout`` (s) bounds
    every exchange, boot included; ``plugin``: the library of :func:`build_plugin` (count
    instructions) or None; ``icount``: run QEMU with ``-icount shift=0`` so that the SysTick
    counts of each step (``ticks``, one list entry per step) measure instructions independently of
    the plugin (:data:`INSTRUCTIONS_PER_TICK`). ``work_dir`` holds the FIFOs, QEMU's log and the
    plugin's output."""

    firmware: Firmware
    work_dir: Path
    plugin: Path | None = None
    timeout: float = 10.0
    icount: bool = False
    ticks: list = field(default_factory=list, init=False, repr=False)
    _proc: subprocess.Popen | None = field(default=None, init=False, repr=False)

    def __enter__(self) -> "PilSession":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:
        """Create the FIFOs, boot QEMU, check the firmware's hello against nothing but itself
        (dimensions are read from it: ``nx, nr, nu, nw, real``)."""
        if shutil.which(QEMU) is None:
            raise FirmwareError(qemu_missing() or f"{QEMU} not found")
        self.work_dir = Path(self.work_dir)
        self.work_dir.mkdir(parents=True, exist_ok=True)
        for name in ("pil.in", "pil.out"):
            path = self.work_dir / name
            path.unlink(missing_ok=True)
            os.mkfifo(path)
        # O_RDWR on both ends: opening never blocks, and the firmware's opens return at once
        self._to = os.open(self.work_dir / "pil.in", os.O_RDWR)
        self._from = os.open(self.work_dir / "pil.out", os.O_RDWR | os.O_NONBLOCK)
        self._counts = self.work_dir / "insn_count.txt"
        self._counts.unlink(missing_ok=True)
        cmd = [QEMU, "-M", MACHINE, "-nographic", "-monitor", "none", "-serial", "none",
               "-semihosting-config", "enable=on,target=native", "-kernel", str(self.firmware.elf.resolve())]
        if self.icount:
            cmd += ["-icount", "shift=0"]
        if self.plugin is not None:
            cmd += ["-plugin", f"{Path(self.plugin).resolve()},begin={self.firmware.marker_begin:#x},"
                               f"end={self.firmware.marker_end:#x},out={self._counts.resolve()}"]
        self._log = open(self.work_dir / "qemu.log", "wb")
        self._proc = subprocess.Popen(cmd, cwd=self.work_dir, stdin=subprocess.DEVNULL,
                                      stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True)
        hello = struct.unpack("<8I", self._read(32, "boot"))
        if hello[0] != _MAGIC or hello[1] != _VERSION:
            self._fail(f"bad hello {hello[:2]} (expected {_MAGIC:#x}, version {_VERSION})")
        self.nx, self.nr, self.nu, self.nw, real_size, self.state_size = hello[2:]
        self.real = {4: "float", 8: "double"}.get(real_size) or self._fail(f"real size {real_size}")
        code = "f" if self.real == "float" else "d"
        self._req = struct.Struct(f"<II{self.nx + self.nr}{code}")
        self._rep = struct.Struct(f"<iIII{self.nu}{code}")
        self._seq = 0

    def step(self, x, r) -> tuple[int, np.ndarray]:
        """Send ``x`` (nx,) and ``r`` (nr,), rounded to the firmware's real type; return its
        ``(rc, u (nu,))``."""
        self._seq += 1
        os.write(self._to, self._req.pack(_CMD_STEP, self._seq, *np.asarray(x, dtype=float),
                                          *np.asarray(r, dtype=float)))
        rc, seq, ticks, _, *u = self._rep.unpack(self._read(self._rep.size, f"step {self._seq}"))
        if seq != self._seq:
            self._fail(f"reply to request {seq}, expected {self._seq}")
        self.ticks.append(ticks)
        return rc, np.array(u)

    def finish(self) -> PilStats:
        """Ask the firmware to scan its stack and exit; wait for QEMU; return the figures."""
        os.write(self._to, self._req.pack(_CMD_DONE, 0, *([0.0] * (self.nx + self.nr))))
        magic, high_water, steps, _ = struct.unpack("<4I", self._read(16, "finish"))
        if magic != _MAGIC:
            self._fail(f"bad end-of-run reply {magic:#x}")
        try:
            rc = self._proc.wait(self.timeout)
        except subprocess.TimeoutExpired:
            self._fail("QEMU did not exit after the run", PilTimeout)
        if rc != 0:
            self._fail(f"firmware exited with code {rc}")
        counts = None
        if self.plugin is not None:
            n, total, lo, hi = map(int, self._counts.read_text().split())
            counts = InstructionCounts(n, total / n if n else float("nan"), lo, hi)
        self.close()
        return PilStats(steps, high_water, self.state_size, counts)

    def close(self) -> None:
        """Stop QEMU (if still running) and release the FIFOs; idempotent."""
        if self._proc is not None:
            if self._proc.poll() is None:
                os.killpg(self._proc.pid, signal.SIGKILL)
                self._proc.wait()
            self._proc = None
            self._log.close()
            os.close(self._to)
            os.close(self._from)

    def _fail(self, message: str, kind: type = FirmwareError):
        """Stop QEMU and raise ``kind`` with ``message`` and the end of QEMU's output."""
        self.close()
        text = (self.work_dir / "qemu.log").read_text(errors="replace").strip()
        raise kind(f"PIL run of {self.firmware.elf}: {message}; QEMU output: {text[-2000:] or '(none)'}")

    def _read(self, n: int, what: str) -> bytes:
        """Exactly ``n`` bytes from the firmware within ``timeout``, else :class:`FirmwareError`."""
        data, deadline = b"", time.monotonic() + self.timeout
        while len(data) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                self._fail(f"no reply within {self.timeout:g} s at {what} (firmware hung?)", PilTimeout)
            ready, _, _ = select.select([self._from], [], [], min(left, 0.05))
            if ready:
                data += os.read(self._from, n - len(data))
                continue
            rc = self._proc.poll()
            if rc is not None:
                reason = _EXITS.get(rc, "exit")
                self._fail(f"firmware stopped at {what}: exit code {rc} ({reason})")
        return data
