"""docs/glossary.md defines the course's own words, and the chapters link it (issue 30, item 6).

Every chapter's first cell links the glossary; every ``glossary.md#anchor`` a notebook links is
an entry of it; the words the strict reader met before their definition (preset, floor, tau0
runs, run summary, annulled, rliable, IQM, bootstrap, Ornstein-Uhlenbeck) each have an entry,
and each of them is linked from the notebook where it is first used.
"""
import re
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")

ROOT = Path(__file__).resolve().parents[1]
GLOSSARY = ROOT / "docs" / "glossary.md"
CHAPTERS = [p for p in sorted((ROOT / "notebooks").glob("ch[1-6]_*.ipynb"))]
#: word -> (its anchor, the notebook that uses it first and must link it there)
REQUIRED = {"preset": ("preset", "ch4"), "floor": ("floor", "ch4"), "tau0": ("tau0", "ch4"),
            "run summary": ("run-summary", "ch4"), "annulled": ("annulled", "ch4"),
            "rliable": ("rliable", "ch1"), "IQM": ("iqm", "ch1"), "bootstrap": ("bootstrap", "ch1"),
            "Ornstein-Uhlenbeck": ("ornstein-uhlenbeck", "ch2")}


def _anchors():
    return set(re.findall(r'<a id="([\w-]+)"></a>', GLOSSARY.read_text()))


def _markdown(path):
    return "\n".join(c.source for c in nbformat.read(path, as_version=4).cells
                     if c.cell_type == "markdown")


def test_every_required_word_has_an_entry():
    missing = [word for word, (anchor, _) in REQUIRED.items() if anchor not in _anchors()]
    assert not missing, f"docs/glossary.md has no entry for {missing}"


@pytest.mark.parametrize("path", CHAPTERS, ids=[p.stem for p in CHAPTERS])
def test_each_chapter_links_the_glossary_and_only_to_its_entries(path):
    first = nbformat.read(path, as_version=4).cells[0].source
    assert "../docs/glossary.md" in first, f"{path.name}: the first cell does not link the glossary"
    linked = set(re.findall(r"glossary\.md#([\w-]+)", _markdown(path)))
    assert not linked - _anchors(), f"{path.name} links missing entries {sorted(linked - _anchors())}"


def test_each_word_is_linked_where_the_course_first_uses_it():
    text = {p.stem.split("_")[0]: _markdown(p) for p in CHAPTERS}
    missing = [f"{word} ({chapter})" for word, (anchor, chapter) in REQUIRED.items()
               if f"glossary.md#{anchor}" not in text[chapter]]
    assert not missing, f"not linked at first use: {missing}"
