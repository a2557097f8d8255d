"""eval.tables: the Markdown lines of a results table, and the refusal of a row whose cell
count differs from the header's."""

import pytest

from eval.tables import markdown_table


def test_a_header_and_two_rows_are_written_as_every_results_table_is():
    lines = markdown_table(["env", "frames/s", "share"], [["pointmass", 2547, "84%"], ("reacher2", 3578.0, "")])
    assert lines == ["| env | frames/s | share |",
                     "|---|---|---|",
                     "| pointmass | 2547 | 84% |",
                     "| reacher2 | 3578.0 | |"]


def test_an_escaped_pipe_stays_in_its_cell_and_no_rows_leave_the_header():
    assert markdown_table(["\\|r\\| x", ""], iter([])) == ["| \\|r\\| x | |", "|---|---|"]


@pytest.mark.parametrize("row", [["a", "b"], ["a", "b", "c", "d"]])
def test_a_row_with_another_cell_count_than_the_header_is_refused(row):
    with pytest.raises(ValueError, match=f"row 2 of the table has {len(row)} cells, its header 3"):
        markdown_table(["x", "y", "z"], [["1", "2", "3"], row])
