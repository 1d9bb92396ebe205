"""Write the C sources of a controller's sampled-data step (SPEC 4) with the API of SPEC 7.

Files for ``name``: ``nnbs_<name>_eval.c/.h`` (CasADi's code generator: ``with_header``, CSE,
``casadi_int``/``casadi_real`` from the options), ``nnbs_<name>.c/.h`` (the wrapper: state struct,
``init``, ``step`` with non-finite rejection), ``Makefile`` and ``CMakeLists.txt``. Output is a
pure function of the inputs (no timestamps; the CasADi version is stamped) and every file is
written atomically.
"""
from __future__ import annotations

import re
import string
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from .files import write_files_atomic

from .csource import silence_unused_parameters, to_single_precision
from .options import CodegenOptions

__all__ = ["TEMPLATES", "generate", "source_files", "check_name"]

#: Folder of the C/Make/CMake templates (and the host timing harness).
TEMPLATES = Path(__file__).parent / "templates"


def check_name(name: str) -> str:
    """``name`` if it is a lower-case C identifier (it prefixes every file and symbol)."""
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name or ""):
        raise ValueError(f"controller name {name!r}: must match [a-z][a-z0-9_]* (a C identifier)")
    return name


def source_files(name: str) -> tuple[str, ...]:
    """The C files a build compiles, for controller ``name``."""
    return (f"nnbs_{name}.c", f"nnbs_{name}_eval.c")


def _template(filename: str) -> string.Template:
    return string.Template((TEMPLATES / filename).read_text())


def _step_function(controller, Ts: float, eval_name: str, formulation: str) -> ca.Function:
    """The step Function named ``eval_name``: MX with map/loops, or the unrolled SX one."""
    if formulation == "mx":
        return controller.step_mx(Ts, eval_name)
    step = controller.step(Ts)
    args = step.sx_in()
    return ca.Function(eval_name, args, step.call(args), step.name_in(), step.name_out(), {"cse": True})


def _casadi_sources(fun: ca.Function, options: CodegenOptions) -> dict[str, str]:
    """CasADi's ``.c`` and ``.h`` for ``fun`` (generated in a scratch folder, then read back)."""
    # static_aux: CasADi's helpers (casadi_copy, casadi_sq, ...) file-local, so they inline and
    # do not clash between two controllers linked into one firmware
    cg_opts = {"with_header": True, "casadi_int": options.casadi_int, "casadi_real": options.real,
               "static_aux": True}
    with tempfile.TemporaryDirectory(prefix="nnbs-cg-") as tmp:
        cg = ca.CodeGenerator(f"{fun.name()}.c", cg_opts)
        cg.add(fun)
        cg.generate(tmp + "/")
        files = {p.name: p.read_text() for p in sorted(Path(tmp).iterdir())}
    out = {}
    for filename, text in files.items():
        text = silence_unused_parameters(text) if filename.endswith(".c") else text
        out[filename] = to_single_precision(text) if options.real == "float" else text
    return out


def _literal(value: float, real: str) -> str:
    """A C floating literal of ``value`` that round-trips in ``real``."""
    text = repr(float(value)) if real == "double" else format(float(np.float32(value)), ".9g")
    if not re.search(r"[.eE]", text):
        text += ".0"
    return text + ("f" if real == "float" else "")


def _state_order(controller) -> list[str]:
    """One label per state: ``<chain>.x<i>`` at its index (``x<k>`` if no chain uses it)."""
    labels = [f"x{k}" for k in range(controller.nx)]
    for chain in controller.chains:
        for i, s in enumerate(chain.states, start=1):
            labels[s] = f"{chain.name}.x{i}"
    return labels


def generate(controller, Ts: float, w0, name: str, out_dir, options: CodegenOptions | None = None) -> list[Path]:
    """Write the C sources of ``controller``'s sampled-data step (sample time ``Ts`` s, initial
    weights ``w0`` (nw,) baked into ``init``) for controller ``name`` into ``out_dir``.
    Returns the written paths (sorted)."""
    options = options or CodegenOptions()
    check_name(name)
    w0 = np.asarray(w0, dtype=float).reshape(-1)
    if w0.size != controller.layout.nw or not np.all(np.isfinite(w0)):
        raise ValueError(f"generate: w0 must be {controller.layout.nw} finite weights, got {w0.size}")
    out_dir = Path(out_dir)
    fun = _step_function(controller, float(Ts), f"nnbs_{name}_eval", options.formulation)
    files = _casadi_sources(fun, options)
    zero = _literal(0.0, options.real)
    fields = {
        "name": name, "NAME": name.upper(), "casadi_version": ca.__version__, "real": options.real,
        "real_size": 8 if options.real == "double" else 4, "formulation": options.formulation,
        "nx": controller.nx, "nr": controller.nr, "nu": controller.nu, "nw": controller.layout.nw,
        "Ts": _literal(Ts, options.real), "zero": zero,
        "x_order": ", ".join(_state_order(controller)),
        "r_order": ", ".join(f"{c.name}_ref" for c in controller.chains),
        "u_order": ", ".join(f"u_{c.name}" for c in controller.chains),
        "w0": ",\n".join("  " + ", ".join(_literal(v, options.real) for v in w0[k:k + 6])
                         for k in range(0, w0.size, 6)),
    }
    for template, filename in (("nnbs.h.in", f"nnbs_{name}.h"), ("nnbs.c.in", f"nnbs_{name}.c"),
                               ("Makefile.in", "Makefile"), ("CMakeLists.txt.in", "CMakeLists.txt")):
        files[filename] = _template(template).substitute(fields)
    return sorted(write_files_atomic({out_dir / name: text.encode("utf-8") for name, text in files.items()}))
