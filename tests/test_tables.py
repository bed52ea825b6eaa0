"""dylam_np.figures.tables.Table: what a notebook's table shows, in Markdown and as plain text."""
import pytest

from dylam_np.figures.tables import Table


def test_markdown_has_a_header_a_rule_and_one_line_per_row():
    table = Table(["E", "tau", "gap"], [[1, 0.0, "4.85"], [10, 0.9, "0.37"]])
    assert table._repr_markdown_() == ("| E | tau | gap |\n"
                                       "|---|---|---|\n"
                                       "| 1 | 0.0 | 4.85 |\n"
                                       "| 10 | 0.9 | 0.37 |")


def test_a_bar_inside_a_cell_is_escaped_so_it_does_not_split_the_cell():
    md = Table(["line", "max |difference|"], [["(4.4)", "|x| < 1"]])._repr_markdown_()
    assert md.splitlines()[0] == "| line | max \\|difference\\| |"
    assert md.splitlines()[2] == "| (4.4) | \\|x\\| < 1 |"
    # every line has exactly the column separators of two cells
    assert all(line.replace("\\|", "").count("|") == 3 for line in md.splitlines())


def test_plain_text_aligns_each_column_to_its_widest_cell():
    text = repr(Table(["name", "value"], [["a", 1.5], ["longer", -2]]))
    assert text.splitlines() == ["name    value",
                                 "a       1.5  ",
                                 "longer  -2   "]


def test_cells_are_strings_made_once_so_a_later_change_of_the_input_shows_nothing():
    row = [1, 2]
    table = Table(["a", "b"], [row])
    row[0] = 99
    assert table.rows == [["1", "2"]] and table.header == ["a", "b"]


def test_a_row_of_the_wrong_length_is_refused():
    with pytest.raises(ValueError, match="row 1 has 1 cells, the header 2"):
        Table(["a", "b"], [[1, 2], [3]])
