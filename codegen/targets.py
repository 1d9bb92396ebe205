"""Targets: cross-compile for a microcontroller and report sizes; time a step on the host."""
from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from .build import CStep, run_compiler, compile_step_program
from .generate import TEMPLATES, source_files
from .options import CodegenOptions

__all__ = ["TARGETS", "ToolchainMissing", "SizeReport", "StackUse", "cross_compile",
           "cross_compile_step", "step_stack_use", "step_time_ns", "step_timing", "harness_timings",
           "format_size_table"]

#: Cross-compilers and flags per target name.
TARGETS = {
    "cortex-m4": ("arm-none-eabi-gcc", ("-std=c99", "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16",
                                        "-mfloat-abi=hard", "-Os", "-fstack-usage", "-Wall", "-Wextra",
                                        "-Werror", "-pedantic")),
}


class ToolchainMissing(RuntimeError):
    """The cross-compiler of a target is not on PATH."""


@dataclass(frozen=True)
class SizeReport:
    """Sizes in bytes of the objects for ``target`` (``text`` includes read-only data, as
    ``size`` prints it); ``max_stack``: largest stack frame (bytes) and its function;
    ``undefined``: symbols the objects need from libraries."""

    target: str
    text: int
    data: int
    bss: int
    max_stack: int
    max_stack_function: str
    undefined: tuple[str, ...]


def _tool(target: str, tool: str) -> str:
    cc = TARGETS[target][0]
    path = shutil.which(cc[: -len("gcc")] + tool)
    if path is None:
        raise ToolchainMissing(f"{cc[: -len('gcc')] + tool} not found: install the {cc} toolchain "
                               f"(Debian: gcc-arm-none-eabi) to compile for {target}")
    return path


def cross_compile(src_dir, name: str, build_dir, target: str = "cortex-m4") -> SizeReport:
    """Compile controller ``name`` of ``src_dir`` to objects in ``build_dir`` for ``target``
    (warnings fail) and report ``.text/.data/.bss`` (arm-none-eabi-size), the largest frame of
    the ``-fstack-usage`` files and the undefined symbols (``nm -u``)."""
    return cross_compile_step(CStep.generated(src_dir, name), build_dir, target)


def cross_compile_step(step: CStep, build_dir, target: str = "cortex-m4") -> SizeReport:
    """:func:`cross_compile` for any C step (e.g. a hand-written one to compare with)."""
    if target not in TARGETS:
        raise ValueError(f"target {target!r}: must be one of {sorted(TARGETS)}")
    cc, flags = _tool(target, "gcc"), TARGETS[target][1]
    build_dir = Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    objects = []
    for source in step.sources:
        obj = build_dir / Path(source).with_suffix(".o").name
        run_compiler([cc, *flags, "-I", str(step.include), "-c", str(source), "-o", str(obj)])
        objects.append(obj)
    sizes = subprocess.run([_tool(target, "size"), *map(str, objects)], capture_output=True,
                           text=True, check=True).stdout.splitlines()[1:]
    text, data, bss = (sum(int(line.split()[k]) for line in sizes) for k in range(3))
    frames = [(int(line.split("\t")[1]), line.split("\t")[0].rsplit(":", 1)[-1])
              for obj in objects for line in obj.with_suffix(".su").read_text().splitlines()]
    stack, function = max(frames)
    nm = subprocess.run([_tool(target, "nm"), "-u", *map(str, objects)], capture_output=True,
                        text=True, check=True).stdout
    undefined = sorted(s for s in {line.split()[-1] for line in nm.splitlines() if line.strip().startswith("U ")}
                       if not s.startswith(step.prefix))          # defined in another of its objects
    return SizeReport(target, text, data, bss, stack, function, tuple(undefined))


def step_time_ns(src_dir, name: str, build_dir, options: CodegenOptions | None = None,
                 steps: int = 200_000) -> float:
    """Host time per ``step`` call in ns, from the C harness ``templates/bench.c`` (-O2 by default)."""
    return step_timing(src_dir, name, build_dir, options, steps)[0]


def step_timing(src_dir, name: str, build_dir, options: CodegenOptions | None = None,
                steps: int = 200_000, n_exp: int = 36, repeats: int = 1) -> tuple[float, float]:
    """``(step_ns, floor_ns)``: host ns per ``step`` call and per ``n_exp`` calls of ``exp``
    (``expf`` for float), timed in the same binary (``templates/bench.c``); best of ``repeats``."""
    return harness_timings({name: CStep.generated(src_dir, name)}, build_dir, options, steps, n_exp,
                           repeats)[name]


def harness_timings(c_steps: dict[str, CStep], build_dir, options: CodegenOptions | None = None,
                    steps: int = 200_000, n_exp: int = 36, repeats: int = 1) -> dict[str, tuple[float, float]]:
    """``{label: (step_ns, floor_ns)}`` for each C step of ``c_steps``: the harness
    ``templates/bench.c`` built for each with the same compiler and flags, the binaries run in
    turn ``repeats`` times (one run, so that ratios between them compare like with like); best of
    ``repeats`` per figure."""
    exes = {label: compile_step_program([TEMPLATES / "bench.c"], step, Path(build_dir) / f"bench_{label}",
                                        options, ("-D_POSIX_C_SOURCE=199309L",))
            for label, step in c_steps.items()}
    runs: dict[str, list[tuple[float, float]]] = {label: [] for label in exes}
    for _ in range(repeats):
        for label, exe in exes.items():
            out = subprocess.run([str(exe), str(steps), str(n_exp)], capture_output=True, text=True,
                                 check=True).stdout.split()
            runs[label].append((float(out[0]), float(out[1])))
    return {label: (min(r[0] for r in rs), min(r[1] for r in rs)) for label, rs in runs.items()}


#: A row of :func:`format_size_table`: (label, sizes, host ns/step or None).
SizeRow = tuple[str, SizeReport, float | None]


def format_size_table(rows: list[SizeRow], anchor: SizeRow | None = None) -> str:
    """Markdown table: one row per ``(label, report, host ns/step or None)``. ``anchor``: the
    hand-written step measured in the same run (same cross flags, same host harness and flags),
    printed as the last row; the "/ hand-written" columns are each row's ratio to it, "-" without
    one (the comparison does not apply) or without a host time."""
    lines = ["| variant | target | .text | .data | .bss | max stack frame | text / hand-written | "
             "ns/step (host) | ns / hand-written | library calls |", "|" + "---|" * 10]
    for label, rep, ns in rows + ([anchor] if anchor else []):
        text_ratio = f"{rep.text / anchor[1].text:.2f}x" if anchor else "-"
        ns_ratio = f"{ns / anchor[2]:.2f}x" if anchor and None not in (ns, anchor[2]) else "-"
        lines.append(f"| {label} | {rep.target} | {rep.text} | {rep.data} | {rep.bss} | "
                     f"{rep.max_stack} B ({rep.max_stack_function}) | {text_ratio} | "
                     f"{'-' if ns is None else f'{ns:.0f}'} | {ns_ratio} | {' '.join(rep.undefined) or '-'} |")
    return "\n".join(lines)


_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "[^"]*\\n(\d+) bytes \((\w+)\)')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')


@dataclass(frozen=True)
class StackUse:
    """Worst-case stack of ``step``: ``bytes`` along the deepest call ``chain`` (frames from
    ``-fstack-usage``, graph from ``-fcallgraph-info``); ``external``: library callees, whose
    stack is not counted."""

    bytes: int
    chain: tuple[str, ...]
    external: tuple[str, ...]

    def __str__(self) -> str:
        return (f"{self.bytes} B via {' -> '.join(self.chain)}; library calls not counted: "
                f"{', '.join(self.external) or '-'}")


def step_stack_use(src_dir, name: str, build_dir, cc: str, flags) -> StackUse:
    """Compile controller ``name`` of ``src_dir`` with ``cc`` and ``flags`` and return the worst-case
    stack of ``nnbs_<name>_step``. Raises ``ValueError`` on dynamic stack use or recursion."""
    src, build_dir = Path(src_dir), Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    frames: dict[str, int] = {}
    edges: dict[str, set[str]] = {}
    for source in source_files(name):
        obj = build_dir / source.replace(".c", ".o")
        run_compiler([cc, *flags, "-fstack-usage", "-fcallgraph-info=su", "-I", str(src), "-c",
              str(src / source), "-o", str(obj)])
        graph = obj.with_suffix(".ci").read_text()
        for fn, size, kind in _NODE.findall(graph):
            if kind != "static":
                raise ValueError(f"{fn}: stack use is {kind}, not static")
            frames[fn] = int(size)
        for a, b in _EDGE.findall(graph):
            edges.setdefault(a, set()).add(b)
    external: set[str] = set()

    def deepest(fn: str, seen: tuple[str, ...]) -> tuple[int, tuple[str, ...]]:
        if fn in seen:
            raise ValueError(f"recursion: {' -> '.join(seen + (fn,))}")
        if fn not in frames:
            external.add(fn)
            return 0, ()
        best = max((deepest(g, seen + (fn,)) for g in sorted(edges.get(fn, ()))), default=(0, ()))
        return frames[fn] + best[0], (fn,) + best[1]

    size, chain = deepest(f"nnbs_{name}_step", ())
    return StackUse(size, chain, tuple(sorted(external)))
