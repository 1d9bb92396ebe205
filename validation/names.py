"""The rules for names, in one place (pure Python): a scenario's or a problem's name names files
and folders; a controller's name prefixes every generated C file and symbol.

``nnbs.codegen`` may check the names it is given with :func:`c_name_problem` too (the rule
imports nothing but :mod:`re`).
"""
from __future__ import annotations

import re

__all__ = ["MAX_NAME_LENGTH", "NAME_RULE", "C_NAME_RULE", "name_problem", "c_name_problem", "c_name"]

#: Longest name (scenario, problem, controller): it names files (255 bytes on common file
#: systems) and prefixes C identifiers (C99 guarantees 63 significant characters).
MAX_NAME_LENGTH = 64
#: What a scenario's or problem's name must be.
NAME_RULE = (f"must be a string of 1-{MAX_NAME_LENGTH} letters, digits, '_', '.', '-' (at most "
             f"{MAX_NAME_LENGTH} characters, the first a letter or digit: it names files)")
#: What a controller's name must be.
C_NAME_RULE = (f"must be a lower-case C identifier of at most {MAX_NAME_LENGTH} characters starting "
               "with a letter (it prefixes every generated file and symbol)")

_NAME = re.compile(rf"[A-Za-z0-9][A-Za-z0-9_.-]{{0,{MAX_NAME_LENGTH - 1}}}")
_C_NAME = re.compile(rf"[a-z][a-z0-9_]{{0,{MAX_NAME_LENGTH - 1}}}")


def name_problem(name: object) -> str | None:
    """Why ``name`` cannot name a scenario or a problem (:data:`NAME_RULE`), or None.

    Parameters
    ----------
    name : object
        The candidate name.

    Returns
    -------
    str or None
        The rule it breaks, or None when it is a valid name.
    """
    return None if isinstance(name, str) and _NAME.fullmatch(name) else NAME_RULE


def c_name_problem(name: object) -> str | None:
    """Why ``name`` cannot prefix generated C files and symbols (:data:`C_NAME_RULE`), or None.

    Parameters
    ----------
    name : object
        The candidate controller name.

    Returns
    -------
    str or None
        The rule it breaks, or None when it is a valid controller name.
    """
    return None if isinstance(name, str) and _C_NAME.fullmatch(name) else C_NAME_RULE


def c_name(name: str) -> str:
    """The controller name derived from a scenario, problem or plant model name: lower case, every
    character other than a letter, digit or ``_`` replaced by ``_`` (``"paper-literal"`` ->
    ``"paper_literal"``).

    Parameters
    ----------
    name : str
        A name (see :data:`NAME_RULE`).

    Returns
    -------
    str
        The derived name; check it with :func:`c_name_problem` (it may start with a digit).
    """
    return re.sub(r"[^a-z0-9_]", "_", name.lower())
