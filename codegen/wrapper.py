"""The template fields of the C API wrapper ``nnbs_<name>.c`` (README, Embedded C): the chain
functions and their tables and loop for the "chains" formulation, the one CasADi call of the
"mx"/"sx" formulations, and the initial weights. Every C body is a template of
``templates/step/``; Python computes only the numbers and names that fill them."""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from nnbs.symbolic import factor_weight_update

from .template import fill

__all__ = ["ChainCode", "chain_code", "chain_fields", "eval_fields", "initial_weight_fields", "literal"]


@dataclass(frozen=True)
class ChainCode:
    """One chain structure's C function.

    Parameters
    ----------
    cname : str
        Its C name, ``nnbs_<name>_chain<g>``.
    function : casadi.Function
        ``(xs, r, w, p) -> (theta, u, coef)`` split at the weight update
        (:func:`nnbs.symbolic.factor_weight_update`), or the whole ``(theta, u, w_next)``.
    chains : list of int
        The chains it steps.
    weights : list of int
        Their weight indices, chain-major.
    parameters : ndarray (len(chains), np)
        One parameter row per chain.
    blocks : list of (int, int, int) or None
        The weight blocks of the split function; None for a whole one.
    """

    cname: str
    function: ca.Function
    chains: list[int]
    weights: list[int]
    parameters: np.ndarray
    blocks: list[tuple[int, int, int]] | None


def chain_code(controller, Ts: float, name: str) -> list[ChainCode]:
    """The C functions of a controller, one per chain structure.

    Parameters
    ----------
    controller : nnbs.symbolic.Controller
    Ts : float
        Sample time, s.
    name : str
        Controller name.

    Returns
    -------
    list of ChainCode
        Of ``controller.chain_groups(Ts)``, each split at its weight update when every structure
        allows it, else all whole (the wrapper then has one loop form).
    """
    whole, split = [], []
    for g, group in enumerate(controller.chain_groups(Ts)):
        cname = f"nnbs_{name}_chain{g}"
        args = group.function.sx_in()
        fun = ca.Function(cname, args, group.function.call(args), group.function.name_in(),
                          group.function.name_out(), {"cse": True})
        whole.append(ChainCode(cname, fun, group.chains, group.weights, group.parameters, None))
        split.append(factor_weight_update(fun))
    if any(s is None for s in split):
        return whole
    return [ChainCode(c.cname, s.function, c.chains, c.weights, c.parameters, s.blocks)
            for c, s in zip(whole, split)]


def literal(value: float, real: str) -> str:
    """A C floating literal that round-trips.

    Parameters
    ----------
    value : float
    real : str
        "double" or "float" (``f`` suffix, shortest float32 digits).

    Returns
    -------
    str
    """
    text = repr(float(value)) if real == "double" else format(float(np.float32(value)), ".9g")
    if not re.search(r"[.eE]", text):
        text += ".0"
    return text + ("f" if real == "float" else "")


def _c_array(values: Sequence, fmt: Callable) -> str:
    """A C initializer list ``{a, b, ...}`` of ``values`` formatted by ``fmt``."""
    return "{" + ", ".join(fmt(v) for v in values) + "}"


def _work_sizes(header: str) -> dict[str, str]:
    """``sz_arg/res/iw/w``: the largest ``*_SZ_ARG`` ... ``*_SZ_W`` of a CasADi header (what the
    generated code uses; for SX code the work vector is local variables, ``SZ_W`` 0)."""
    return {f"sz_{k.lower()}": str(max(int(v) for v in re.findall(rf"_SZ_{k} (\d+)", header)))
            for k in ("ARG", "RES", "IW", "W")}


def chain_fields(controller, chains: list[ChainCode], name: str, real: str, header: str) -> dict[str, str]:
    """Template fields ``tables``, ``locals``, ``compute`` and the work sizes of the "chains"
    formulation: per-chain tables and the loop of ``step`` over the chains.

    Parameters
    ----------
    controller : nnbs.symbolic.Controller
    chains : list of ChainCode
        Of :func:`chain_code`.
    name : str
        Controller name.
    real : str
        "double" or "float" (the literals' type).
    header : str
        CasADi's header of the chain functions (for the work sizes).

    Returns
    -------
    dict of str to str
    """
    base = {"NAME": name.upper()}
    nu = controller.nu
    fn, order, w_at, params = [""] * nu, [0] * nu, [0] * nu, [np.zeros(0)] * nu
    for code in chains:
        size = len(code.weights) // len(code.chains)
        for k, j in enumerate(code.chains):
            fn[j], order[j], w_at[j], params[j] = (code.cname, controller.chains[j].order,
                                                   code.weights[k * size], code.parameters[k])
            if code.weights[k * size:(k + 1) * size] != list(range(w_at[j], w_at[j] + size)):
                raise ValueError("generate: the weights of a chain must be contiguous")
    maxn, maxp = max(order), max(len(p) for p in params)
    states = [list(controller.chains[j].states) + [0] * (maxn - order[j]) for j in range(nu)]
    ft = " and, finite-time option, [k (one per step); gamma]" if any(
        c.finite_time is not None for c in controller.chains) else ""
    rows = ",\n".join("    " + _c_array(list(p) + [0.0] * (maxp - len(p)), lambda v: literal(v, real))
                      for p in params)
    tables = fill("step/chain_tables.c.in", {
        **base, "parameters": "[K; g_min; beta; xi; eta] (one per step)" + ft, "max_order": maxn,
        "states": _c_array(states, lambda row: _c_array(row, str)), "w_at": _c_array(w_at, str),
        "max_parameters": maxp, "parameter_rows": rows})
    if len(chains) == 1:
        call, n = chains[0].cname, str(order[0])
    else:
        tables += fill("step/chain_dispatch.c.in", {**base, "orders": _c_array(order, str),
                                                     "functions": _c_array(fn, str)})
        call, n = "fn[j]", "order[j]"
    if chains[0].blocks is None:
        results, update = fill("step/chain_results.c.in", {}), ""
        locals_ = fill("step/chain_locals.c.in", {"max_order": maxn})
    else:
        blocks = [c.blocks for c in chains]
        maxb = max(len(b) for b in blocks)
        tables += fill("step/weight_blocks.c.in", {
            "structures": len(blocks), "block_counts": _c_array([len(b) for b in blocks], str),
            "max_blocks": maxb, "blocks": _c_array([list(b) + [(0, 0, 0)] * (maxb - len(b)) for b in blocks],
                                                   lambda bs: _c_array(bs, lambda row: _c_array(row, str)))})
        if len(chains) > 1:
            group = [0] * nu
            for g, c in enumerate(chains):
                for j in c.chains:
                    group[j] = g
            tables += fill("step/chain_groups.c.in", {**base, "groups": _c_array(group, str)})
        sizes = {b[1] for bs in blocks for b in bs}
        results = fill("step/chain_results_factored.c.in", {})
        update = fill("step/weight_update.c.in", {
            "group": "group[j]" if len(chains) > 1 else "0",
            "size": str(sizes.pop()) if len(sizes) == 1 else "blk[1]"})     # a literal when all agree
        funs = [c.function for c in chains]
        locals_ = fill("step/chain_locals_factored.c.in", {
            "max_order": maxn, "max_theta": max(f.nnz_out(0) for f in funs),
            "max_coef": max(f.nnz_out(2) for f in funs)})
    compute = fill("step/chain_compute.c.in", {**base, "order": n, "results": results, "call": call,
                                                "update": update})
    return {"tables": tables, "compute": compute, "locals": locals_, **_work_sizes(header)}


def eval_fields(name: str) -> dict[str, str]:
    """Template fields of the "mx"/"sx" formulations: one call of ``nnbs_<name>_eval``.

    Parameters
    ----------
    name : str
        Controller name.

    Returns
    -------
    dict of str to str
    """
    return {"tables": "", "locals": "",
            "compute": fill("step/eval_compute.c.in", {"name": name, "NAME": name.upper()}),
            **{f"sz_{k}": f"nnbs_{name}_eval_SZ_{k.upper()}" for k in ("arg", "res", "iw", "w")}}


def initial_weight_fields(w0: np.ndarray, real: str) -> dict[str, str]:
    """Template fields of the initial weights: the non-zero entries as index and value tables
    (most weights start at zero: README, Deviations).

    Parameters
    ----------
    w0 : ndarray (nw,)
    real : str
        "double" or "float".

    Returns
    -------
    dict of str to str
    """
    at = np.flatnonzero(w0)
    rows = lambda items, fmt: ",\n".join("    " + ", ".join(fmt(v) for v in items[k:k + 6])  # noqa: E731
                                         for k in range(0, len(items), 6)) or "    0"
    return {"w0_count": str(len(at)), "w0_size": str(max(len(at), 1)),
            "w0_index": "uint16_t" if w0.size <= 0xFFFF else "uint32_t",
            "w0_at": rows(list(at), lambda v: f"{v}u"), "w0_val": rows(list(w0[at]), lambda v: literal(v, real))}
