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
import string
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from .files import write_files_atomic

from .csource import (drop_null_checks, drop_output_writes, inline_fmax,
                      silence_unused_parameters, to_single_precision)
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


def _factor_update(fun: ca.Function):
    """Split the chain Function ``fun`` ``(xs, r, w, p) -> (theta, u, w_next)`` at its weight update.
    Every ``w_next[k]`` of the SX step (``nnbs.symbolic.controller._weight_update``) is
    ``w[k] + ((c_b * theta_j) - (d_b * w[k]))`` (form 0), or ``w[k] - ((c_b * theta_j) + (d_b *
    w[k]))`` (form 1, where CasADi moved a negation of the drive ``u`` out), with per-block scalars
    ``c_b``, ``d_b`` (``c_b * 1`` folded to ``c_b`` at a bias entry). Returns ``(Function (xs, r, w,
    p) -> (theta, u, coef), blocks)``: ``theta`` the distinct basis values used, ``coef = [c_0,
    d_0, c_1, d_1, ...]`` with ``c_b`` negated for form 1, ``blocks`` rows ``(first weight, size,
    first theta)``. The wrapper's loop ``w + ((c * theta) - (d * w))`` then performs CasADi's
    operations in CasADi's order: the same values (``x * 1 == x``; ``+`` and ``*`` commute exactly;
    ``w - (X + Y) == w + ((-X) - Y)`` exactly, up to the sign of a zero). None when an entry has
    another form."""
    args = fun.sx_in()
    theta_out, u, w_next = fun.call(args)
    w = args[2]
    h = lambda e: e.element_hash()
    in_theta = {h(theta_out[k]) for k in range(theta_out.numel())}
    one = ca.SX(1)
    unique, where, blocks = [], {}, []

    def pair(e, known):
        """``(other factor, matched factor)`` of the product ``e`` whose one factor is ``known``."""
        if e.is_op(ca.OP_MUL):
            for a, b in ((0, 1), (1, 0)):
                if known(e.dep(b)):
                    return e.dep(a), e.dep(b)
        return None

    for k in range(w_next.numel()):
        e, wk = w_next[k], w[k]
        is_w = lambda x: h(x) == h(wk)
        if e.is_op(ca.OP_ADD) and (is_w(e.dep(0)) or is_w(e.dep(1))):
            form, rest = 0, e.dep(1) if is_w(e.dep(0)) else e.dep(0)          # w + (X - Y)
            if not rest.is_op(ca.OP_SUB):
                return None
            X, Y = rest.dep(0), rest.dep(1)
        elif e.is_op(ca.OP_SUB) and is_w(e.dep(0)) and e.dep(1).is_op(ca.OP_ADD):
            form, rest = 1, e.dep(1)                                             # w - (X + Y)
            X, Y = (rest.dep(0), rest.dep(1)) if pair(rest.dep(1), is_w) else (rest.dep(1), rest.dep(0))
        else:
            return None
        decay = pair(Y, is_w)
        if decay is None:
            return None
        (c, t), d = pair(X, lambda x: h(x) in in_theta) or (X, one), decay[0]
        if h(t) not in where:
            where[h(t)] = len(unique)
            unique.append(t)
        j, last = where[h(t)], blocks[-1] if blocks else None
        if (last and h(last[4]) == h(c) and h(last[5]) == h(d) and last[3] == form
                and last[0] + last[1] == k and last[2] + last[1] == j):
            last[1] += 1
        else:
            blocks.append([k, 1, j, form, c, d])
    coef = [x for b in blocks for x in ((-b[4] if b[3] else b[4]), b[5])]
    out = ca.Function(fun.name(), args, [ca.vertcat(*unique), u, ca.vertcat(*coef)],
                      fun.name_in(), ["theta", "u", "coef"], {"cse": True})
    return out, [tuple(b[:3]) for b in blocks]


def _chain_functions(controller, Ts: float, name: str):
    """``[(C name, chain Function, chain indices, weight indices, parameter rows, blocks)]`` per
    chain structure (see ``Controller.step_mx``), each Function renamed to its C name, split at
    the weight update by :func:`_factor_update` when every structure allows it (``blocks`` its
    rows), else whole (``blocks`` None)."""
    out = []
    for g, (fun, group, weights, params) in enumerate(controller._chain_groups(Ts)):
        cname = f"nnbs_{name}_chain{g}"
        args = fun.sx_in()
        whole = ca.Function(cname, args, fun.call(args), fun.name_in(), fun.name_out(), {"cse": True})
        out.append([cname, whole, group, weights, params, _factor_update(whole)])
    if any(c[5] is None for c in out):
        return [tuple(c[:5]) + (None,) for c in out]
    return [(c[0], c[5][0], *c[2:5], c[5][1]) for c in out]


def _c_array(values, fmt) -> str:
    return "{" + ", ".join(fmt(v) for v in values) + "}"


def _work_sizes(header: str) -> dict[str, str]:
    """``sz_arg/res/iw/w``: the largest ``*_SZ_ARG`` ... ``*_SZ_W`` of a CasADi header (what the
    generated code uses; for SX code the work vector is local variables, ``SZ_W`` 0)."""
    return {f"sz_{k.lower()}": str(max(int(v) for v in re.findall(rf"_SZ_{k} (\d+)", header)))
            for k in ("ARG", "RES", "IW", "W")}


def _chain_wrapper(controller, chains, name: str, real: str, header: str) -> dict[str, str]:
    """Template fields of the "chains" formulation: per-chain tables and the loop of ``step``
    (``header``: CasADi's header, for the work sizes)."""
    NAME = name.upper()
    nu = controller.nu
    fn, order, w_at, params = [None] * nu, [0] * nu, [0] * nu, [None] * nu
    for cname, fun, group, weights, rows, _ in chains:
        size = len(weights) // len(group)
        for k, j in enumerate(group):
            fn[j], order[j], w_at[j], params[j] = cname, controller.chains[j].order, weights[k * size], rows[k]
            if weights[k * size:(k + 1) * size] != list(range(w_at[j], w_at[j] + size)):
                raise ValueError("generate: the weights of a chain must be contiguous")
    maxn, maxp = max(order), max(len(p) for p in params)
    states = [list(controller.chains[j].states) + [0] * (maxn - order[j]) for j in range(nu)]
    lit = lambda v: _literal(v, real)
    ft = " and, finite-time option, [k (one per step); gamma]" if any(
        c.finite_time is not None for c in controller.chains) else ""
    tables = ["  /* Per chain j (chain j tracks r[j], commands u[j]): its states in x, its first weight in w,",
              f"   * its parameters [K; g_min; beta; xi; eta] (one per step){ft}. */",
              f"  static const int states[NNBS_{NAME}_NU][{maxn}] = "
              + _c_array(states, lambda row: _c_array(row, str)) + ";",
              f"  static const int w_at[NNBS_{NAME}_NU] = {_c_array(w_at, str)};",
              f"  static const nnbs_real p[NNBS_{NAME}_NU][{maxp}] = {{"]
    tables += ["    " + _c_array(list(p) + [0.0] * (maxp - len(p)), lit) + ("," if j < nu - 1 else "")
               for j, p in enumerate(params)]
    tables.append("  };")
    if len(chains) == 1:
        call, n = chains[0][0], str(order[0])
    else:
        sig = "const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int"
        tables.append(f"  static const int order[NNBS_{NAME}_NU] = {_c_array(order, str)};")
        tables.append(f"  static int (*const fn[NNBS_{NAME}_NU])({sig}) = {_c_array(fn, str)};")
        call, n = "fn[j]", "order[j]"
    factored = chains[0][5] is not None
    if factored:
        rows = [c[5] for c in chains]
        maxb = max(len(b) for b in rows)
        tables.append("  /* weight blocks of a chain structure: first weight, size, first theta (one c, d each) */")
        tables.append(f"  static const int nblocks[{len(rows)}] = {_c_array([len(b) for b in rows], str)};")
        tables.append(f"  static const int blocks[{len(rows)}][{maxb}][3] = "
                      + _c_array([list(b) + [(0, 0, 0)] * (maxb - len(b)) for b in rows],
                                 lambda bs: _c_array(bs, lambda row: _c_array(row, str))) + ";")
        if len(chains) > 1:
            group = [0] * nu
            for g, c in enumerate(chains):
                for j in c[2]:
                    group[j] = g
            tables.append(f"  static const int group[NNBS_{NAME}_NU] = {_c_array(group, str)};")
        g = "group[j]" if len(chains) > 1 else "0"
        sizes = {b[1] for r in rows for b in r}
        size = str(sizes.pop()) if len(sizes) == 1 else "blk[1]"     # a literal when all agree
        res = ("      s->res[0] = theta;\n      s->res[1] = &u[j];\n      s->res[2] = coef;\n")
        update = f"""      for (b = 0; b < nblocks[{g}]; ++b) {{
        const int *blk = blocks[{g}][b];
        const nnbs_real *wb = &s->w[w_at[j] + blk[0]];
        const nnbs_real *tb = &theta[blk[2]];
        nnbs_real *nb = &s->w_next[w_at[j] + blk[0]];
        const nnbs_real c = coef[2 * b];
        const nnbs_real d = coef[(2 * b) + 1];
        for (k = 0; k < {size}; ++k) {{
          nb[k] = wb[k] + ((c * tb[k]) - (d * wb[k]));   /* eq. (22), forward Euler */
        }}
      }}
"""
        funs = [c[1] for c in chains]
        locals_ = (f"\n  int j;\n  int b;\n  int k;\n  nnbs_real xs[{maxn}];\n"
                   f"  nnbs_real theta[{max(f.nnz_out(0) for f in funs)}];\n"
                   f"  nnbs_real coef[{max(f.nnz_out(2) for f in funs)}];")
    else:
        res = ("      s->res[0] = NULL;     /* theta: orders the algorithm, never written */\n"
               "      s->res[1] = &u[j];\n      s->res[2] = &s->w_next[w_at[j]];\n")
        update, locals_ = "", f"\n  int j;\n  nnbs_real xs[{maxn}];"
    compute = f"""    for (j = 0; j < NNBS_{NAME}_NU; ++j) {{
      for (i = 0; i < {n}; ++i) {{
        xs[i] = x[states[j][i]];
      }}
      s->arg[0] = xs;
      s->arg[1] = &r[j];
      s->arg[2] = &s->w[w_at[j]];
      s->arg[3] = p[j];
{res}      if ({call}(s->arg, s->res, s->iw, s->work, 0) != 0) {{
        break;
      }}
{update}    }}
    if (j < NNBS_{NAME}_NU) {{
      code = NNBS_{NAME}_E_EVAL;
"""
    return {"tables": "\n".join(tables) + "\n", "compute": compute,
            "locals": locals_, "scratch_field": "", **_work_sizes(header)}


def _initial_weights(w0: np.ndarray, real: str) -> dict[str, str]:
    """Template fields of the initial weights (nw,): the non-zero entries as index and value
    tables (most weights start at zero: README, Deviations)."""
    at = np.flatnonzero(w0)
    rows = lambda items, fmt: ",\n".join("    " + ", ".join(fmt(v) for v in items[k:k + 6])
                                         for k in range(0, len(items), 6)) or "    0"
    return {"w0_count": str(len(at)), "w0_size": str(max(len(at), 1)),
            "w0_index": "uint16_t" if w0.size <= 0xFFFF else "uint32_t",
            "w0_at": rows(list(at), lambda v: f"{v}u"), "w0_val": rows(list(w0[at]), lambda v: _literal(v, real))}


def _eval_wrapper(name: str) -> dict[str, str]:
    """Template fields of the "mx"/"sx" formulations: one call of ``nnbs_<name>_eval``."""
    NAME = name.upper()
    compute = f"""    s->arg[0] = x;
    s->arg[1] = r;
    s->arg[2] = s->w;
    s->res[0] = u;
    s->res[1] = s->w_next;
    if (nnbs_{name}_eval(s->arg, s->res, s->iw, s->work, 0) != 0) {{
      code = NNBS_{NAME}_E_EVAL;
"""
    return {"tables": "", "compute": compute, "locals": "", "scratch_field": "",
            **{f"sz_{k}": f"nnbs_{name}_eval_SZ_{k.upper()}" for k in ("arg", "res", "iw", "w")}}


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
    if options.formulation == "chains":
        chains = _chain_functions(controller, float(Ts), name)
        files = _casadi_sources([c[1] for c in chains], options, f"nnbs_{name}_eval", null_checks=False,
                                unread_output=None if chains[0][5] is not None else 0)
        wrapper = _chain_wrapper(controller, chains, name, options.real, files[f"nnbs_{name}_eval.h"])
    else:
        fun = _step_function(controller, float(Ts), f"nnbs_{name}_eval", options.formulation)
        files = _casadi_sources([fun], options, f"nnbs_{name}_eval")
        wrapper = _eval_wrapper(name)
    zero = _literal(0.0, options.real)
    double = options.real == "double"
    fields = {
        "name": name, "NAME": name.upper(), "casadi_version": ca.__version__, "real": options.real,
        "real_size": 8 if options.real == "double" else 4, "formulation": options.formulation,
        "nx": controller.nx, "nr": controller.nr, "nu": controller.nu, "nw": controller.layout.nw,
        "Ts": _literal(Ts, options.real), "zero": zero, **wrapper,
        "bits": "uint64_t" if double else "uint32_t", "sign_shift": 63 if double else 31,
        "exp_mask": "UINT64_C(0x7ff0000000000000)" if double else "UINT32_C(0x7f800000)",
        "exp_one": "UINT64_C(0x0010000000000000)" if double else "UINT32_C(0x00800000)",
        "x_order": ", ".join(_state_order(controller)),
        "r_order": ", ".join(f"{c.name}_ref" for c in controller.chains),
        "u_order": ", ".join(f"u_{c.name}" for c in controller.chains),
        **_initial_weights(w0, options.real),
    }
    for template, filename in (("nnbs.h.in", f"nnbs_{name}.h"), ("nnbs.c.in", f"nnbs_{name}.c"),
                               ("Makefile.in", "Makefile"), ("CMakeLists.txt.in", "CMakeLists.txt")):
        files[filename] = _template(template).substitute(fields)
    return sorted(write_files_atomic({out_dir / name: text.encode("utf-8") for name, text in files.items()}))
