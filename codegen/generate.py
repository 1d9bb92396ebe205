"""Write the C sources of a controller's sampled-data step with the C API of the README, Embedded C.

Files for ``name``: ``nnbs_<name>_eval.c/.h`` (CasADi's code generator: ``with_header``, CSE,
``casadi_int``/``casadi_real`` from the options), ``nnbs_<name>.c/.h`` (the wrapper: state struct,
``init``, ``step`` with non-finite rejection), ``Makefile`` and ``CMakeLists.txt``. With the
default formulation "chains" the CasADi file holds one chain's step per chain structure
(``nnbs_<name>_chain<g>``, the SX Function ``Controller.step_mx`` maps) and the wrapper calls it
once per chain on that chain's slices of ``x``, ``r``, ``u`` and the weights, so no output is
copied; the SX null-pointer tests are dropped (the wrapper passes every buffer). Output is a
pure function of the inputs (no timestamps; the CasADi version is stamped) and every file is
written atomically.
"""
from __future__ import annotations

import re
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from .csource import (drop_null_checks, drop_output_writes, inline_fmax,
                      silence_unused_parameters, to_single_precision)
from .files import write_files_atomic
from .options import CodegenOptions
from .template import fill
from .wrapper import chain_code, chain_fields, eval_fields, initial_weight_fields, literal

__all__ = ["generate", "source_files", "check_name"]


def check_name(name: str) -> str:
    """Check a controller name (it prefixes every file and symbol).

    Parameters
    ----------
    name : str

    Returns
    -------
    str
        ``name``, if it is a lower-case C identifier; else ``ValueError`` names the rule.
    """
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name or ""):
        raise ValueError(f"controller name {name!r}: must match [a-z][a-z0-9_]* (a C identifier)")
    return name


def source_files(name: str) -> tuple[str, ...]:
    """The C files a build compiles, for controller ``name``.

    Parameters
    ----------
    name : str

    Returns
    -------
    tuple of str
        File names (no folder).
    """
    return (f"nnbs_{name}.c", f"nnbs_{name}_eval.c")


def _step_function(controller, Ts: float, eval_name: str, formulation: str) -> ca.Function:
    """The step Function named ``eval_name``: MX with map/loops, or the unrolled SX one."""
    if formulation == "mx":
        return controller.step_mx(Ts, eval_name)
    step = controller.step(Ts)
    args = step.sx_in()
    return ca.Function(eval_name, args, step.call(args), step.name_in(), step.name_out(), {"cse": True})


def _casadi_sources(funs, options: CodegenOptions, filename: str, null_checks: bool = True,
                    unread_output: int | None = None) -> dict[str, str]:
    """CasADi's ``<filename>.c`` and ``.h`` for the Functions ``funs`` (generated in a scratch
    folder, then read back), ``fmax`` inlined (:func:`nnbs.codegen.csource.inline_fmax`);
    ``null_checks=False`` drops the SX null-pointer tests; ``unread_output``: index of an output
    whose stores are dropped (no caller reads it)."""
    # static_aux: CasADi's helpers (casadi_copy, casadi_sq, ...) file-local, so they inline and
    # do not clash between two controllers linked into one firmware
    cg_opts = {"with_header": True, "casadi_int": options.casadi_int, "casadi_real": options.real,
               "static_aux": True}
    with tempfile.TemporaryDirectory(prefix="nnbs-cg-") as tmp:
        cg = ca.CodeGenerator(f"{filename}.c", cg_opts)
        for fun in funs:
            cg.add(fun)
        cg.generate(tmp + "/")
        files = {p.name: p.read_text() for p in sorted(Path(tmp).iterdir())}
    out = {}
    for filename, text in files.items():
        if filename.endswith(".c"):
            text = inline_fmax(text if null_checks else drop_null_checks(text))
            if unread_output is not None:
                text = drop_output_writes(text, unread_output)
            text = silence_unused_parameters(text)
        out[filename] = to_single_precision(text) if options.real == "float" else text
    return out


def _state_order(controller) -> list[str]:
    """One label per state: ``<chain>.x<i>`` at its index (``x<k>`` if no chain uses it)."""
    labels = [f"x{k}" for k in range(controller.nx)]
    for chain in controller.chains:
        for i, s in enumerate(chain.states, start=1):
            labels[s] = f"{chain.name}.x{i}"
    return labels


def generate(controller, Ts: float, w0, name: str, out_dir, options: CodegenOptions | None = None) -> list[Path]:
    """Write the C sources of a controller's sampled-data step (the files of the module docstring).

    Parameters
    ----------
    controller : nnbs.symbolic.Controller
    Ts : float
        Sample time, s.
    w0 : array_like (nw,)
        Initial weights, baked into ``init``.
    name : str
        Controller name (a lower-case C identifier: it prefixes every file and symbol).
    out_dir : str or Path
        Output folder (written all-or-nothing).
    options : CodegenOptions, optional

    Returns
    -------
    list of Path
        The written files, sorted.
    """
    options = options or CodegenOptions()
    check_name(name)
    w0 = np.asarray(w0, dtype=float).reshape(-1)
    if w0.size != controller.layout.nw or not np.all(np.isfinite(w0)):
        raise ValueError(f"generate: w0 must be {controller.layout.nw} finite weights, got {w0.size}")
    out_dir = Path(out_dir)
    if options.formulation == "chains":
        chains = chain_code(controller, float(Ts), name)
        files = _casadi_sources([c.function for c in chains], options, f"nnbs_{name}_eval", null_checks=False,
                                unread_output=None if chains[0].blocks is not None else 0)
        wrapper = chain_fields(controller, chains, name, options.real, files[f"nnbs_{name}_eval.h"])
    else:
        fun = _step_function(controller, float(Ts), f"nnbs_{name}_eval", options.formulation)
        files = _casadi_sources([fun], options, f"nnbs_{name}_eval")
        wrapper = eval_fields(name)
    zero = literal(0.0, options.real)
    double = options.real == "double"
    fields = {
        "name": name, "NAME": name.upper(), "casadi_version": ca.__version__, "real": options.real,
        "real_size": 8 if options.real == "double" else 4, "formulation": options.formulation,
        "nx": controller.nx, "nr": controller.nr, "nu": controller.nu, "nw": controller.layout.nw,
        "Ts": literal(Ts, options.real), "zero": zero, **wrapper,
        "bits": "uint64_t" if double else "uint32_t", "sign_shift": 63 if double else 31,
        "exp_mask": "UINT64_C(0x7ff0000000000000)" if double else "UINT32_C(0x7f800000)",
        "exp_one": "UINT64_C(0x0010000000000000)" if double else "UINT32_C(0x00800000)",
        "x_order": ", ".join(_state_order(controller)),
        "r_order": ", ".join(f"{c.name}_ref" for c in controller.chains),
        "u_order": ", ".join(f"u_{c.name}" for c in controller.chains),
        **initial_weight_fields(w0, options.real),
    }
    for template, filename in (("nnbs.h.in", f"nnbs_{name}.h"), ("nnbs.c.in", f"nnbs_{name}.c"),
                               ("Makefile.in", "Makefile"), ("CMakeLists.txt.in", "CMakeLists.txt")):
        files[filename] = fill(template, fields)
    return sorted(write_files_atomic({out_dir / name: text.encode("utf-8") for name, text in files.items()}))
