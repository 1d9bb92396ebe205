"""nnbs.tables: every text table of the project, against the exact text."""
from __future__ import annotations

from nnbs.tables import MISSING, cell, checks_table, fixed_columns, markdown_row, markdown_table, padded_table


def test_cell_writes_a_number_or_the_missing_mark():
    assert cell(0.0012345) == "0.00123" and cell(1234.5, ".2e") == "1.23e+03" and cell(3.0, "+.2f") == "+3.00"
    assert cell(None) == MISSING == "-"


def test_markdown_table():
    assert markdown_row(["a", 1, None]) == "| a | 1 | None |"
    assert markdown_table(("x", "y"), [(1, "b"), ("", 2.5)]) == "| x | y |\n|---|---|\n| 1 | b |\n|  | 2.5 |"
    assert markdown_table(("only",), []) == "| only |\n|---|"


def test_a_pipe_in_a_cell_is_escaped_so_the_row_keeps_its_cells():
    assert markdown_row(["max |e|", "a|b"]) == "| max \\|e\\| | a\\|b |"
    assert padded_table(("|u|",), [("1",)]) == ["| \\|u\\| |", "|-------|", "| 1     |"]


def test_checks_table():
    assert checks_table([("bound a", "1e-3", True), ("bound b", "2", False)]) == (
        "| check | value | ok |\n|---|---|---|\n| bound a | 1e-3 | yes |\n| bound b | 2 | NO |")


def test_padded_table_pads_every_column_to_its_widest_cell():
    assert padded_table(("runs", "1 thread"), [(3, "12.5"), (1000, "7")]) == [
        "| runs | 1 thread |", "|------|----------|", "| 3    | 12.5     |", "| 1000 | 7        |"]


def test_fixed_columns_pad_all_but_the_last_cell():
    assert fixed_columns([("Ts (s)", "radius", "simulation"), ("0.001", "0.98", "ok (T = 5 s)")], (9, 8)) == [
        "  Ts (s)   | radius  | simulation", "  0.001    | 0.98    | ok (T = 5 s)"]
    assert fixed_columns([("a", "b")], (3,), indent="", separator=": ") == ["a  : b"]
