"""``nnbs bench``: the performance table of issue 5, every row measured in one run.

Each row runs in its own Python subprocess (``python -m nnbs.bench.runner --row NAME``), so that
its peak memory is that process's peak resident set size (``resource.getrusage(RUSAGE_SELF)
.ru_maxrss``, which includes the interpreter and imports: compare with the ``imports`` row).
Timings are wall-clock on a shared machine; compare ratios, not absolute figures.

Sections: (1) one controller step; (2) the "paper" loop (real-time factor and ratio to the fast
path, per simulated second, so rows with a shorter ``--quick`` horizon stay comparable);
(3) code generation + compile time; (4) batch throughput; peak memory is a column of every row.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import timeit
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

__all__ = ["BenchConfig", "QUICK", "FULL", "run_bench", "format_table"]

#: Scenario of every row.
SCENARIO = "paper"
#: Name of the generated controller (README, Embedded C).
CONTROLLER = "quadrotor"


@dataclass(frozen=True)
class BenchConfig:
    """``loop_T``: horizon (s) of the slow loops (Python loop, input_output_response, CVODES);
    the fast path always runs the full 20 s. ``batch_T``: horizon (s) of each batch run;
    ``batch_runs``/``threads``: batch sizes and thread counts; ``harness_steps``: steps timed
    by the C harness; ``repeats``: best-of repeats of the short timings."""

    quick: bool
    loop_T: float
    batch_T: float
    batch_runs: tuple[int, ...] = (1, 10, 100, 1000)
    threads: tuple[int, ...] = (1, 2)
    harness_steps: int = 200_000
    repeats: int = 5


QUICK = BenchConfig(quick=True, loop_T=2.0, batch_T=1.0, harness_steps=100_000, repeats=3)
FULL = BenchConfig(quick=False, loop_T=20.0, batch_T=20.0)


# ------------------------------------------------------------------------------------------------
# Rows (each runs in a child process; returns plain data)
# ------------------------------------------------------------------------------------------------
def _problem(T: float | None = None):
    """The problem of the "paper" scenario, with horizon ``T`` (s) if given."""
    from dataclasses import replace
    from nnbs.scenarios import load_problem
    problem = load_problem(SCENARIO)
    return problem if T is None else replace(problem, T=T)


def _best(fn: Callable[[], object], repeats: int) -> float:
    """Best wall time (s) of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def _per_call(fn: Callable[[], object], repeats: int) -> float:
    """Seconds per call of a fast ``fn`` (timeit, best of ``repeats``)."""
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    return min(timer.repeat(repeats, number)) / number


def _row_imports(cfg: BenchConfig) -> dict:
    import casadi, control, numpy  # noqa: F401  (the memory baseline of every row)
    return {}


def _row_step_numpy(cfg: BenchConfig) -> dict:
    from nnbs.oracle import quadrotor_loop
    loop = quadrotor_loop(_problem())
    ctrl = loop.controller()
    x, r, w = [0.01] * 8, loop.references(0.3), loop.w0
    return {"us": 1e6 * _per_call(lambda: ctrl.step(x, r, w, loop.Ts), cfg.repeats)}


def _row_step_casadi(cfg: BenchConfig) -> dict:
    import numpy as np
    p = _problem()
    step = p.controller.step(p.Ts)
    x, r = np.full(8, 0.01), np.array(p.reference(0.3, p.p)).ravel()
    return {"us": 1e6 * _per_call(lambda: step(x, r, p.w0), cfg.repeats)}


def _exp_count() -> int:
    """``exp`` operations in one controller step (counted in the CasADi graph)."""
    import casadi as ca
    p = _problem()
    f = p.controller.step(p.Ts)
    return sum(f.instruction_id(k) == ca.OP_EXP for k in range(f.n_instructions()))


def _generate_controller(out_dir: Path, real: str) -> tuple[list[Path], float]:
    """README, Embedded C sources of the "paper" controller via ``nnbs.codegen.generate``; (paths, seconds)."""
    from nnbs.codegen.generate import generate
    from nnbs.codegen.options import CodegenOptions
    p = _problem()
    start = time.perf_counter()
    paths = generate(p.controller, p.Ts, p.w0, CONTROLLER, out_dir, CodegenOptions(real=real))
    return paths, time.perf_counter() - start


def _harness_options():
    from nnbs.codegen.options import CodegenOptions
    return CodegenOptions(cflags=("-std=c99", "-O2"))


def _row_native(cfg: BenchConfig) -> dict:
    """Native C loop (harness, -O2) for double and float, plus codegen + compile time
    (``nnbs.codegen.generate`` + ``nnbs.codegen.build`` of the shared library). For float, the hand-written
    anchor step runs in the same harness with the same flags, in turn with the generated one."""
    from nnbs.codegen import CStep, build
    from nnbs.codegen.targets import harness_timings
    from nnbs.bench.anchor import ANCHOR, anchor_applies
    n_exp = _exp_count()
    out: dict = {"exp_per_step": n_exp}
    for real in ("double", "float"):
        with tempfile.TemporaryDirectory(prefix="nnbs-bench-") as tmp:
            tmp = Path(tmp)
            _, t_gen = _generate_controller(tmp, real)
            start = time.perf_counter()
            build(tmp, CONTROLLER, tmp / "lib")  # what a user gets: codegen's own flags
            t_cc = time.perf_counter() - start
            # the one step harness (codegen/templates/bench.c), -O2: step and exp floor in one binary
            c_steps = {CONTROLLER: CStep.generated(tmp, CONTROLLER),
                       **({"anchor": ANCHOR} if anchor_applies(SCENARIO, real) else {})}
            timings = harness_timings(c_steps, tmp / "bench", _harness_options(), cfg.harness_steps,
                                      n_exp, cfg.repeats)
            step_ns, floor_ns = timings[CONTROLLER]
            out[real] = {"step_ns": step_ns, "floor_ns": floor_ns, "ratio": step_ns / floor_ns,
                         "generate_s": t_gen, "compile_s": t_cc}
            if "anchor" in timings:
                a_ns, a_floor = timings["anchor"]
                out[real].update(anchor_ns=a_ns, anchor_floor_ns=a_floor, anchor_ratio=a_ns / a_floor,
                                 vs_anchor=step_ns / a_ns)
    return out


def _row_step_ctypes(cfg: BenchConfig) -> dict:
    """Compiled controller step through ``codegen``'s ctypes binding (generate, build, load)."""
    import numpy as np
    from nnbs.checks.loop import compiled_controller
    with tempfile.TemporaryDirectory(prefix="nnbs-bench-") as tmp:
        with compiled_controller(_problem(), tmp) as binding:
            x, r = np.full(8, 0.01), np.zeros(4)
            return {"us": 1e6 * _per_call(lambda: binding.step(x, r), cfg.repeats)}


def _loop_row(T: float, run: Callable[[], object], repeats: int = 1) -> dict:
    wall = _best(run, repeats)
    return {"T": T, "wall_s": wall, "rtf": T / wall}


def _row_loop_python(cfg: BenchConfig) -> dict:
    from nnbs.oracle import quadrotor_loop, simulate_sampled
    loop = quadrotor_loop(_problem(cfg.loop_T))
    return _loop_row(cfg.loop_T, lambda: simulate_sampled(loop))


def _row_loop_iosys(cfg: BenchConfig) -> dict:
    """python-control on the sampled-data loop as a discrete-time ``nlsys`` (dt = Ts) whose
    update is one sample of the loop (CasADi ``sampled_step_function``), like for like."""
    import control as ct
    import numpy as np
    from nnbs.sim.sampled import sampled_step_function
    p = _problem(cfg.loop_T)
    sample = sampled_step_function(p)
    system = ct.nlsys(lambda t, s, u, params: np.array(sample(s, t, p.p)[0]).ravel(), None, inputs=0,
                      states=sample.size1_in(0), dt=p.Ts, name="sampled_loop")
    t = np.arange(p.samples + 1) * p.Ts
    s0 = np.concatenate([p.x0, p.w0])
    return _loop_row(cfg.loop_T, lambda: ct.input_output_response(system, T=t, X0=s0))


def _row_loop_integrator(cfg: BenchConfig) -> dict:
    from nnbs.sim.continuous import simulate_continuous
    p = _problem(cfg.loop_T)
    row = _loop_row(cfg.loop_T, lambda: simulate_continuous(p))
    row["method"] = f"CVODES {p.continuous.method}, continuous-time loop"
    return row


def _row_loop_fast(cfg: BenchConfig) -> dict:
    from nnbs.sim.fast.horizon import CompileOptions, compile_horizon, simulate_fast
    p = _problem()
    with tempfile.TemporaryDirectory(prefix="nnbs-bench-cache-") as cache:
        options = CompileOptions(cache_dir=Path(cache))
        compiled = compile_horizon(p, options)
        row = _loop_row(p.T, lambda: simulate_fast(p, options), repeats=cfg.repeats)
        lib = compiled.library_path
        row.update(compile_s=compiled.compile_time, per_sample_ns=1e9 * row["wall_s"] / compiled.problem.samples)
        row["library_bytes"] = lib.stat().st_size
    return row


def _row_batch(cfg: BenchConfig) -> dict:
    from dataclasses import replace

    import numpy as np
    from nnbs.sim.fast.horizon import CompileOptions, compile_horizon
    with tempfile.TemporaryDirectory(prefix="nnbs-bench-cache-") as cache:
        compiled = compile_horizon(_problem(cfg.batch_T), CompileOptions(cache_dir=Path(cache)))
        rng = np.random.default_rng(0)
        table = {}
        for n in cfg.batch_runs:
            problems = [replace(compiled.problem, x0=0.05 * rng.standard_normal(8)) for _ in range(n)]
            compiled.run_batch(problems, 1, collect=lambda r: r.status)   # warm-up: pooled buffers
            for threads in cfg.threads:
                wall = _best(lambda: compiled.run_batch(problems, threads, collect=lambda r: r.status), 1)
                stats = compiled.batch_stats     # where the time went (C calls, Python, CPU)
                table[f"{n}x{threads}"] = {"runs": n, "threads": threads, "wall_s": wall, "runs_per_s": n / wall,
                                           "c_s": stats["c_s"], "python_s": stats["python_s"],
                                           "cpu_s": stats["cpu_s"], "cores_used": stats["cpu_s"] / stats["wall_s"]}
    return {"T": cfg.batch_T, "table": table}


ROWS: dict[str, Callable[[BenchConfig], dict]] = {
    "imports": _row_imports, "step_numpy": _row_step_numpy, "step_casadi": _row_step_casadi,
    "step_ctypes": _row_step_ctypes, "native": _row_native, "loop_python": _row_loop_python,
    "loop_iosys": _row_loop_iosys, "loop_integrator": _row_loop_integrator,
    "loop_fast": _row_loop_fast, "batch": _row_batch,
}


def _child(name: str, cfg: BenchConfig) -> dict:
    """Run row ``name`` in this process; adds ``peak_rss_mib``; errors become ``missing``."""
    try:
        row = ROWS[name](cfg)
    except Exception as exc:  # a row that cannot run is reported, not fatal
        row = {"missing": f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"[:300]}
    row["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return row


def _run_row(name: str, cfg: BenchConfig) -> dict:
    """Row ``name`` in a fresh subprocess (its peak RSS is that process's)."""
    cmd = [sys.executable, "-m", "nnbs.bench.runner", "--row", name, "--config", json.dumps(asdict(cfg))]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode:
        return {"missing": f"row process failed: {proc.stderr.strip().splitlines()[-1:]}"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_bench(cfg: BenchConfig, rows: tuple[str, ...] = tuple(ROWS), progress: Callable[[str], None] = lambda s: None) -> dict:
    """Every row of ``rows`` (names of :data:`ROWS`), each in its own subprocess."""
    start = time.perf_counter()
    results = {}
    for name in rows:
        progress(name)
        results[name] = _run_row(name, cfg)
    import casadi
    return {"config": asdict(cfg), "machine": _machine(), "casadi": casadi.__version__,
            "rows": results, "bench_wall_s": time.perf_counter() - start}


def _machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "system": platform.platform(), "cc": shutil.which(os.environ.get("CC", "gcc"))}


# ------------------------------------------------------------------------------------------------
# Table and goals
# ------------------------------------------------------------------------------------------------
def _mem(row: dict) -> str:
    return f"{row['peak_rss_mib']:.0f} MiB" if "peak_rss_mib" in row else ""


def _row(rows: dict, name: str) -> dict:
    return rows.get(name) or {"missing": "row not run"}


def _missing(row: dict) -> str | None:
    return f"not measured: {row['missing']}" if "missing" in row else None


def _table(header: tuple[str, ...], lines: list[tuple]) -> list[str]:
    cells = [header] + [tuple(str(c) for c in line) for line in lines]
    widths = [max(len(c[i]) for c in cells) for i in range(len(header))]
    fmt = lambda c: "| " + " | ".join(v.ljust(w) for v, w in zip(c, widths)) + " |"
    return [fmt(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [fmt(c) for c in cells[1:]]


def _goals(rows: dict) -> list[tuple[str, bool | None, str]]:
    """(goal, met (None: not measured), measured figure and what limits it)."""
    goals = []
    fast, native = rows.get("loop_fast", {}), rows.get("native", {})
    if "rtf" in fast:
        goals.append(("fast path >= 2000x real time", fast["rtf"] >= 2000,
                      f"{fast['rtf']:.0f}x ({fast['per_sample_ns']:.0f} ns per sample: RK4 plant + "
                      f"controller step; the step alone is ~{native.get('double', {}).get('step_ns', float('nan')):.0f} ns in C)"))
        for name, label in (("loop_iosys", "input_output_response"), ("loop_python", "Python per-step loop")):
            row = rows.get(name, {})
            if "rtf" in row:
                ratio = fast["rtf"] / row["rtf"]
                goals.append((f"fast path >= 100x faster than {label}", ratio >= 100, f"{ratio:.0f}x"))
    for real in ("double", "float"):
        if real in native:
            r = native[real]
            vs = (f"; {r['vs_anchor']:.2f}x the hand-written anchor ({r['anchor_ns']:.0f} ns, "
                  f"{r['anchor_ratio']:.1f}x its floor)" if "vs_anchor" in r else "")
            goals.append((f"native C step ({real}) <= 1.5x its exp floor", r["ratio"] <= 1.5,
                          f"{r['ratio']:.1f}x ({r['step_ns']:.0f} ns vs {r['floor_ns']:.0f} ns for "
                          f"{native['exp_per_step']} exp: the rest is the 160-weight update (22) with projection{vs})"))
    if "double" in native:
        total = native["double"]["generate_s"] + native["double"]["compile_s"]
        goals.append(("codegen + compile <= 2 s", total <= 2.0, f"{total:.2f} s"))
    batch = rows.get("batch", {}).get("table", {})
    sizes = sorted({v["runs"] for v in batch.values()})
    if sizes and f"{sizes[-1]}x2" in batch:
        big = sizes[-1]
        speed = batch[f"{big}x2"]["runs_per_s"] / batch[f"{big}x1"]["runs_per_s"]
        goals.append(("batch: 2 threads >= 1.7x 1 thread", speed >= 1.7,
                      f"{speed:.2f}x at {big} runs" + _batch_cause(batch[f"{big}x1"], batch[f"{big}x2"])))
    return goals


def _batch_cause(one: dict, two: dict) -> str:
    """What the measured batch figures say limits 2 threads vs 1 (from ``run_batch``'s stats)."""
    if "c_s" not in one or "c_s" not in two:
        return ""
    c_speed = one["c_s"] / max(two["c_s"], 1e-12)
    text = (f" (C calls {1e3 * one['c_s']:.0f} -> {1e3 * two['c_s']:.0f} ms = {c_speed:.2f}x; Python assembling "
            f"results {1e3 * two['python_s']:.0f} ms, serial; process used {two['cores_used']:.2f} cores")
    if c_speed < 1.7 and two["cores_used"] < 1.7:
        text += ": the 2 C threads kept fewer than 2 cores busy inside run_batch"
    elif two["python_s"] > 0.5 * two["wall_s"]:
        text += ": Python assembly of the results dominates"
    return text + ")"


def format_table(report: dict) -> str:
    """The bench table of issue 5 as Markdown (sections 1-4, peak memory per row, goals)."""
    rows, cfg = report["rows"], report["config"]
    out = [f"nnbs bench{' --quick' if cfg['quick'] else ''}: {report['machine']['cpu']}, "
           f"{report['machine']['cores']} cores, Python {report['machine']['python']}, CasADi {report['casadi']}",
           "Peak memory: peak RSS of the row's own subprocess (resource.getrusage ru_maxrss), "
           f"interpreter and imports included (imports alone: {_mem(_row(rows, 'imports'))}).", ""]
    # 1. one controller step
    lines = []
    for name, label in (("step_numpy", "numpy reference (ReferenceController.step)"),
                        ("step_casadi", "CasADi Function call from Python (Controller.step)"),
                        ("step_ctypes", "compiled C through ctypes (codegen binding)")):
        row = _row(rows, name)
        lines.append((label, _missing(row) or f"{row['us']:.2f} us", "", "", _mem(row)))
    native = _row(rows, "native")
    for real in ("double", "float"):
        r = native.get(real)
        if r is None:
            lines.append((f"native C loop, {real}", _missing(native) or "not measured", "", "", ""))
            continue
        vs = f"{r['vs_anchor']:.2f}x" if "vs_anchor" in r else "-"
        lines.append((f"native C loop, {real} (harness, -O2)", f"{r['step_ns']:.0f} ns", f"{r['ratio']:.2f}x", vs,
                      _mem(native)))
        lines.append((f"exp floor, {real} ({native['exp_per_step']} exp, same harness)", f"{r['floor_ns']:.0f} ns",
                      "1x", "", ""))
        if "anchor_ns" in r:
            lines.append((f"hand-written anchor, {real} (same harness, flags and run)", f"{r['anchor_ns']:.0f} ns",
                          f"{r['anchor_ratio']:.2f}x", "1x", ""))
            lines.append((f"exp floor, anchor's binary ({native['exp_per_step']} exp)", f"{r['anchor_floor_ns']:.0f} ns",
                          "1x", "", ""))
    out += ["1. One controller step (vs anchor: generated / hand-written anchor step, validation/bench/anchor_step.c;"
            " \"-\": the anchor is the float step only)",
            *_table(("path", "time per step", "step/floor", "vs anchor", "peak memory"), lines), ""]
    # 2. the paper loop
    fast = _row(rows, "loop_fast")
    lines = []
    for name, label in (("loop_python", "Python per-step loop, numpy reference"),
                        ("loop_iosys", "python-control input_output_response (discrete nlsys, dt = Ts)"),
                        ("loop_integrator", "CasADi integrator (CVODES, continuous-time loop)"),
                        ("loop_fast", "fast path (compiled horizon, nnbs.sim.fast.horizon)")):
        row = _row(rows, name)
        if "rtf" not in row:
            lines.append((label, _missing(row) or "not measured", "", "", "", ""))
            continue
        ratio = f"{fast['rtf'] / row['rtf']:.0f}x" if "rtf" in fast else "n/a"
        lines.append((label, f"{row['T']:g} s", f"{row['wall_s']:.3f} s", f"{row['rtf']:.0f}x", ratio, _mem(row)))
    out += ["2. The 20 s \"paper\" loop at 1 kHz" + (f" (--quick: slow rows over {cfg['loop_T']:g} s; "
            "ratios are per simulated second)" if cfg["quick"] else ""),
            *_table(("path", "horizon", "wall", "real-time factor", "time / fast path", "peak memory"), lines), ""]
    # 3. codegen + compile
    lines = []
    for real in ("double", "float"):
        r = native.get(real)
        if r:
            lines.append((f"controller ({real}): nnbs.codegen.generate + nnbs.codegen.build",
                          f"{r['generate_s']:.3f} s + {r['compile_s']:.3f} s = {r['generate_s'] + r['compile_s']:.2f} s"))
        else:
            lines.append((f"controller ({real})", _missing(native) or "not measured"))
    if "compile_s" in fast:
        lines.append(("fast path horizon: CasADi C + gcc -O2 -shared", f"{fast['compile_s']:.2f} s"))
    out += ["3. Code generation + compile time", *_table(("what", "time"), lines), ""]
    # 4. batch
    batch = _row(rows, "batch")
    if "table" in batch:
        tab = batch["table"]
        threads = cfg["threads"]
        lines = []
        for n in cfg["batch_runs"]:
            rates = [tab[f"{n}x{k}"]["runs_per_s"] for k in threads]
            lines.append((n, *(f"{v:.1f}" for v in rates), f"{rates[-1] / rates[0]:.2f}x"))
        title = f"4. Batch throughput (runs/s, {batch['T']:g} s horizon per run"
        title += ", --quick: shorter runs)" if cfg["quick"] else ")"
        out += [title + f", peak memory {_mem(batch)}",
                *_table(("runs", *(f"{k} thread{'s' if k > 1 else ''}" for k in threads),
                         f"{threads[-1]}/{threads[0]}"), lines), ""]
    else:
        out += ["4. Batch throughput: " + (_missing(batch) or "not measured"), ""]
    lines = [(g, "met" if ok else ("missed" if ok is False else "n/a"), fig) for g, ok, fig in _goals(rows)]
    out += ["Performance goals", *_table(("goal", "status", "measured"), lines)]
    return "\n".join(out)


def _child_main(argv: list[str]) -> int:
    """Entry point of a row subprocess: prints the row as one JSON line."""
    parser = argparse.ArgumentParser(prog="python -m nnbs.bench.runner")
    parser.add_argument("--row", choices=tuple(ROWS), required=True)
    parser.add_argument("--config", required=True, help="BenchConfig as JSON")
    args = parser.parse_args(argv)
    data = json.loads(args.config)
    cfg = BenchConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})
    print(json.dumps(_child(args.row, cfg)))
    return 0


if __name__ == "__main__":
    sys.exit(_child_main(sys.argv[1:]))
