"""A table of rows for the notebooks: Markdown in Jupyter, aligned plain text anywhere else.

The chapter notebooks print their results as small tables (a gradient per proof line, a
measured gap per queue length, ...). ``Table(header, rows)`` is the one definition they
import: Jupyter shows its ``_repr_markdown_``, a terminal (or a test) its ``repr``. Every
cell is turned into a string once, when the table is made.
"""


class Table:
    """Rows shown as a Markdown table in Jupyter, as aligned plain text anywhere else.

    ``header`` is a sequence of column names, ``rows`` a sequence of rows of any values
    (each shown with ``str``). In Markdown a literal ``|`` inside a cell is escaped, so it
    does not split the cell; in plain text the columns are left-aligned, two spaces apart.
    """

    def __init__(self, header, rows):
        self.header = [str(x) for x in header]
        self.rows = [[str(x) for x in row] for row in rows]
        bad = [k for k, row in enumerate(self.rows) if len(row) != len(self.header)]
        if bad:
            raise ValueError(f"row {bad[0]} has {len(self.rows[bad[0]])} cells, the header "
                             f"{len(self.header)}: {self.rows[bad[0]]!r}")

    def _repr_markdown_(self):
        def cell(x):
            return x.replace("|", "\\|")  # a literal | inside a cell
        lines = ["| " + " | ".join(map(cell, self.header)) + " |",
                 "|" + "---|" * len(self.header)]
        return "\n".join(lines + ["| " + " | ".join(map(cell, row)) + " |" for row in self.rows])

    def __repr__(self):
        table = [self.header] + self.rows
        widths = [max(len(r[k]) for r in table) for k in range(len(self.header))]
        return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in table)
