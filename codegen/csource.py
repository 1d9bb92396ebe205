"""Text transforms of CasADi-generated C: single precision, and no unused-parameter warnings."""
from __future__ import annotations

import re

from .template import fill

__all__ = ["to_single_precision", "silence_unused_parameters", "drop_null_checks", "drop_output_writes",
           "inline_fmax", "DOUBLE_MATH"]

#: C99 <math.h> double functions that have a float twin ``name + "f"``.
DOUBLE_MATH = ("exp", "expm1", "log", "log1p", "log10", "sqrt", "cbrt", "fabs", "fmax", "fmin",
               "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
               "pow", "hypot", "floor", "ceil", "round", "trunc", "fmod", "copysign", "erf")
_FUNCTION = re.compile(r"(?<![\w.])(" + "|".join(DOUBLE_MATH) + r")(\s*\()")
_LITERAL = re.compile(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)(?![\w.])")
_ARG_READ = re.compile(r"\barg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0;")
_RES_WRITE = re.compile(r"\bif \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=)")
_FMAX = re.compile(r"^static casadi_real casadi_fmax\(casadi_real x, casadi_real y\) \{\n.*?^\}\n", re.M | re.S)
_DEFINITION = re.compile(r"^[A-Za-z_][^;#]*\(([^()]*)\) \{$")


def to_single_precision(source: str) -> str:
    """Make C code written for ``double`` single-precision throughout: ``exp(`` -> ``expf(`` (every
    name of :data:`DOUBLE_MATH`) and every floating literal gets an ``f`` suffix, so that with
    ``casadi_real = float`` nothing is promoted to double.

    Parameters
    ----------
    source : str
        C source without the word ``double``.

    Returns
    -------
    str
        The single-precision source; raises ``ValueError`` if ``double`` remains.
    """
    out = _LITERAL.sub(r"\1f", _FUNCTION.sub(r"\1f\2", source))
    if re.search(r"\bdouble\b", out):
        raise ValueError("to_single_precision: the source still names 'double'")
    return out


def silence_unused_parameters(source: str) -> str:
    """Insert ``(void)p;`` at the top of every function definition (CasADi style: the header line
    ends in ``) {`` and the body ends with ``}`` at column 0) whose body does not use ``p``.

    Parameters
    ----------
    source : str

    Returns
    -------
    str
    """
    lines = source.split("\n")
    out, k = [], 0
    while k < len(lines):
        line = lines[k]
        out.append(line)
        match = _DEFINITION.match(line)
        k += 1
        if not match:
            continue
        end = lines.index("}", k)
        body = "\n".join(lines[k:end])
        for param in match.group(1).split(","):
            names = re.findall(r"\w+", param)
            if names and names != ["void"] and not re.search(rf"\b{names[-1]}\b", body):
                out.append(f"  (void){names[-1]};")
    return "\n".join(out)


def drop_null_checks(source: str) -> str:
    """Remove the null-pointer tests of CasADi's SX code: ``a1=arg[0]? arg[0][3] : 0;`` ->
    ``a1=arg[0][3];`` and ``if (res[1]!=0) res[1][2]=a1;`` -> ``res[1][2]=a1;``. Only for
    functions whose every caller passes every input and output buffer (the wrapper of the
    "chains" formulation); the arithmetic is untouched.

    Parameters
    ----------
    source : str

    Returns
    -------
    str
    """
    return _RES_WRITE.sub(r"\2", _ARG_READ.sub(r"arg[\1][\2];", source))


def drop_output_writes(source: str, index: int) -> str:
    """Remove every store ``res[index][k]=...;`` of CasADi's SX code (one statement per line, after
    :func:`drop_null_checks`): for an output that exists only to order the algorithm (the chain
    function's ``theta``, which puts every ``exp`` before the sums) and that no caller reads.

    Parameters
    ----------
    source : str
    index : int
        The output's index.

    Returns
    -------
    str
    """
    return re.sub(rf"^  res\[{index}\]\[\d+\]=[^;\n]*;\n", "", source, flags=re.M)


def inline_fmax(source: str) -> str:
    """Replace the body of CasADi's ``casadi_fmax`` (a call of ``fmax``, which newlib implements
    with two ``fpclassify`` calls) by ``(y != y || x > y) ? x : y``: the same value as C99 ``fmax``
    for every pair (the other argument when one is NaN; NaN when both are), without a library
    call (the body: ``templates/casadi_fmax.c.in``).

    Parameters
    ----------
    source : str

    Returns
    -------
    str
        The source with the body replaced; unchanged without ``casadi_fmax``.
    """
    body = fill("casadi_fmax.c.in", {})
    return _FMAX.sub(lambda _: body, source, count=1)
