"""The one templating method of nnbs's C: template files (``.c.in``, ``.h.in``, ...) whose
``${field}`` placeholders are filled by :class:`string.Template` (``$$`` is a literal ``$``).
Every C body lives in such a file; Python only computes the fields."""
from __future__ import annotations

import string
from pathlib import Path
from typing import Any, Mapping

__all__ = ["TEMPLATES", "fill"]

#: Folder of the controller's templates (wrapper, header, Makefile, CMake) and the host harness.
TEMPLATES = Path(__file__).parent / "templates"


def fill(template, fields: Mapping[str, Any]) -> str:
    """The text of ``template`` with every field replaced.

    Parameters
    ----------
    template : str or Path
        A file name in :data:`TEMPLATES` (e.g. ``"nnbs.c.in"``) or the path of a template
        elsewhere (e.g. beside the code that fills it).
    fields : mapping of str
        A value (formatted with ``str``) for every ``${field}`` of the template.

    Returns
    -------
    str
        The filled text; a field the template names but ``fields`` lacks raises ``KeyError``.
    """
    path = Path(template)
    if not path.is_absolute():
        path = TEMPLATES / path
    return string.Template(path.read_text()).substitute(fields)
