"""Text tables, the one place they are formatted: Markdown pipe tables (every ``summary()`` and
``nnbs`` report), Markdown tables padded to their widest cell (``nnbs bench``), plain columns
of fixed width (``nnbs analyze``), and the cell text of a number that may be missing."""
from __future__ import annotations

from typing import Iterable, Sequence

__all__ = ["MISSING", "cell", "markdown_row", "markdown_table", "checks_table", "padded_table", "fixed_columns"]

#: The text of a missing value (a run that did not finish, a figure that does not apply).
MISSING = "-"


def cell(value: float | None, spec: str = ".3g") -> str:
    """The text of a number, :data:`MISSING` for None.

    Parameters
    ----------
    value : float or None
        The number.
    spec : str
        Its ``format`` spec (``".3g"``, ``".2e"``, ...).

    Returns
    -------
    str
    """
    return MISSING if value is None else format(value, spec)


def _cell_text(value: object) -> str:
    """A cell's text with its pipes escaped (``|e|`` -> ``\\|e\\|``), so that they do not end the cell."""
    return str(value).replace("|", "\\|")


def markdown_row(cells: Sequence[object]) -> str:
    """One row of a Markdown table: ``| a | b |``.

    Parameters
    ----------
    cells : sequence
        The cells, each written with ``str``, a ``|`` in them as ``\\|``.

    Returns
    -------
    str
    """
    return "| " + " | ".join(_cell_text(c) for c in cells) + " |"


def markdown_table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> str:
    """A Markdown table: the header, the ``|---|`` rule and one line per row.

    Parameters
    ----------
    header : sequence
        The column titles.
    rows : iterable of sequences
        The rows, as many cells as the header.

    Returns
    -------
    str
        The lines joined by newlines (no newline at the end).
    """
    return "\n".join([markdown_row(header), "|" + "---|" * len(header)] + [markdown_row(r) for r in rows])


def checks_table(checks: Iterable[tuple[str, str, bool | None]]) -> str:
    """The table of pass/fail checks: ``| check | value | ok |``, ``yes`` or ``NO`` (``-`` for a
    figure that is reported, not judged).

    Parameters
    ----------
    checks : iterable of (str, str, bool or None)
        ``(what, measured value, passed)``; ``passed`` None when not judged.

    Returns
    -------
    str
        Markdown.
    """
    return markdown_table(("check", "value", "ok"), [(what, value, "-" if ok is None else "yes" if ok else "NO")
                                                  for what, value, ok in checks])


def padded_table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> list[str]:
    """A Markdown table whose columns are padded to their widest cell (readable as plain text).

    Parameters
    ----------
    header : sequence of str
        The column titles.
    rows : iterable of sequences
        The rows, as many cells as the header, each written with ``str``, a ``|`` in them as ``\\|``.

    Returns
    -------
    list of str
        The header, the rule (dashes as wide as each column) and the rows.
    """
    cells = [tuple(_cell_text(c) for c in header)] + [tuple(_cell_text(c) for c in row) for row in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(header))]

    def line(values: tuple[str, ...]) -> str:
        return "| " + " | ".join(v.ljust(w) for v, w in zip(values, widths)) + " |"
    return [line(cells[0]), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [line(c) for c in cells[1:]]


def fixed_columns(rows: Iterable[Sequence[str]], widths: Sequence[int], indent: str = "  ",
                  separator: str = "| ") -> list[str]:
    """Plain-text columns of fixed width: every cell but the last padded to its width.

    Parameters
    ----------
    rows : iterable of sequences of str
        The rows (the header first, if any), ``len(widths) + 1`` cells each.
    widths : sequence of int
        The widths of all columns but the last, characters.
    indent : str
        Written before every row.
    separator : str
        Written after every padded cell.

    Returns
    -------
    list of str
    """
    return [indent + "".join(f"{c:<{w}}{separator}" for c, w in zip(row, widths)) + row[len(widths)]
            for row in rows]
