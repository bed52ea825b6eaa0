"""Chapter 6 quotes docs/results.md for the long trainings it does not run: each quote must
still be in that file, so the chapter cannot drift from it.

``dylam_np.course.ch6.RESULTS_QUOTES`` holds, per quote, what it is, the value the notebook
shows (``results_table``) and the passages of docs/results.md it comes from. Each passage must
be in the file word for word (whitespace aside: the file wraps its lines), and each number of
the shown value must be in one of its passages, so the readable table says nothing the file
does not.
"""
import re
from pathlib import Path

import pytest

from dylam_np.course import ch6

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results.md"
#: A number as the table and the file write it: 463,490, 0.983, -68%, +0.060.
NUMBER = re.compile(r"[-+]?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?%?")


def _normalised(text):
    return " ".join(text.split())


@pytest.fixture(scope="module")
def results():
    return _normalised(RESULTS.read_text())


@pytest.mark.parametrize("what, value, passages", ch6.RESULTS_QUOTES,
                         ids=[q[0][:50] for q in ch6.RESULTS_QUOTES])
def test_every_passage_is_in_docs_results(what, value, passages, results):
    missing = [p for p in passages if _normalised(p) not in results]
    assert not missing, f"docs/results.md no longer says {missing[0]!r}: update ch6 ({what})"


@pytest.mark.parametrize("what, value, passages", ch6.RESULTS_QUOTES,
                         ids=[q[0][:50] for q in ch6.RESULTS_QUOTES])
def test_every_number_shown_is_in_its_passages(what, value, passages):
    """Signs aside (the table writes "-68%" as the file does, a count as "3 of 3"); the
    small counts 1-3 that the table's words use ("seed 1", "3 of 3") are not searched."""
    said = {n.lstrip("+-") for n in NUMBER.findall(" ".join(passages))}
    shown = [n for n in NUMBER.findall(value) if n.lstrip("+-") not in said | {"1", "2", "3"}]
    assert not shown, f"{what}: the table shows {shown}, which its passages do not say"


def test_the_table_shows_every_quote_readably():
    table = ch6.results_table()
    assert len(table.rows) == len(ch6.RESULTS_QUOTES) >= 10
    text = table._repr_markdown_()
    assert "+-" in text and "dylam med" not in text      # values, not the file's raw rows
