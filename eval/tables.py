"""Markdown tables, written one way for the tables of every results file."""

from collections.abc import Iterable, Sequence


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> list[str]:
    """The lines of a Markdown table: the header, the separator ``|---|---|`` (one ``---`` per
    column), then one line per row, each as ``| a | b |``.

    Cells are written as ``str`` gives them, an empty one as ``| |``; a ``|`` inside a cell is
    written as it is (escape it as ``\\|`` to keep it in its cell).

    Raises:
        ValueError: a row has another number of cells than the header.
    """
    lines = [_line(header), "|" + "---|" * len(header)]
    for number, row in enumerate(rows, 1):
        if len(row) != len(header):
            raise ValueError(f"row {number} of the table has {len(row)} cells, its header {len(header)}")
        lines.append(_line(row))
    return lines


def _line(cells: Sequence[object]) -> str:
    """One line of a table: ``| a | b |``, an empty cell as ``| |``."""
    return "|" + "|".join(f" {cell} " if str(cell) else " " for cell in cells) + "|"
