"""Answers stay hidden until the student asks for them (issue 30, item 3), in the committed notebooks.

A notebook's *answer sections* are the ones whose heading (level 2 to 4) names solutions or
answers ("## Solutions and answers", "### Answers to the exercises", ...); a section runs to the
next heading of the same or a higher level. In every chapter:

* each such heading is collapsed by default, in JupyterLab (``jp-MarkdownHeadingCollapsed``) and
  in the classic Notebook's collapsible headings (``heading_collapsed``);
* each markdown cell of an answer section but its heading is one folded ``<details>`` block;
* no output of a code cell of an answer section, nor of any cell that runs a worked answer
  (``answers.exercise_k(...)``), shows a number unfolded: every output is a ``<details>`` block
  (``dylam_np.figures.notebook.folded`` makes them: Markdown for the printed lines and tables,
  HTML for a figure), or a checker's line "check_...: passed on N random cases", which gives
  nothing away.

A repository browser ignores the collapsed headings but renders ``<details>``, so the last two
rules are what hide the answers there.
"""
import re
import tempfile
from pathlib import Path

import pytest

from tests.execute_script import load as load_execute_script

nbformat = pytest.importorskip("nbformat")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

#: A heading that opens an answer section.
ANSWER_HEADING = re.compile(r"^(#{2,4}) .*\b(?:Solutions?|Answers?)\b")
#: A checker's verdict on the project's solution: it says nothing an answer says.
CHECK_PASSED = re.compile(r"check_\w+: passed on \d+ random cases")
#: A worked answer's call.
ANSWER_CALL = re.compile(r"\banswers\.exercise_\w+\(")
COLLAPSED = ("jp-MarkdownHeadingCollapsed", "heading_collapsed")

#: Notebooks this test cannot hold yet, each with the reason; the xfail is strict, so the day the
#: notebook is fixed the test says to remove it from here.
NOT_YET = {}


def answer_sections(nb):
    """``[(heading index, [indices of the cells under it])]`` for every answer section of ``nb``."""
    sections, current = [], None
    for index, cell in enumerate(nb.cells):
        heading = (re.match(r"^(#+) ", cell.source) if cell.cell_type == "markdown" else None)
        if heading:
            level = len(heading.group(1))
            if current is not None and level <= current[0]:
                current = None
            if ANSWER_HEADING.match(cell.source.splitlines()[0]):
                current = (level, index, [])
                sections.append(current)
                continue
        if current is not None:
            current[2].append(index)
    return [(index, cells) for _, index, cells in sections]


def _visible(output):
    """What of ``output`` a reader sees unfolded: '' if it is a ``<details>`` block or a
    checker's "passed" line."""
    if output.get("output_type") == "stream":
        return "\n".join(line for line in output.get("text", "").splitlines()
                         if line.strip() and not CHECK_PASSED.fullmatch(line.strip()))
    data = output.get("data", {})
    for mime in ("text/html", "text/markdown"):
        if mime in data:
            text = data[mime] if isinstance(data[mime], str) else "".join(data[mime])
            text = text.strip()
            return "" if text.startswith("<details>") and text.endswith("</details>") else text
    if output.get("output_type") == "error":
        return "\n".join(output.get("traceback", []))
    return data.get("text/plain", "") or "(a figure or another output, unfolded)"


def answer_problems(name, nb):
    """What of ``nb``'s answers a reader sees before asking: one message per slip."""
    problems, in_section = [], set()
    sections = answer_sections(nb)
    if not sections and name.startswith("ch"):       # an appendix need hold no exercises
        problems.append(f"{name}: no answer section (a heading naming solutions or answers)")
    for heading, cells in sections:
        title = nb.cells[heading].source.splitlines()[0]
        meta = nb.cells[heading].get("metadata", {})
        missing = [key for key in COLLAPSED if meta.get(key) is not True]
        if missing:
            problems.append(f"{name}, cell {heading}: {title!r} is not collapsed ({missing} unset)")
        in_section.update(cells)
        for index in cells:
            cell = nb.cells[index]
            source = cell.source.strip()
            if cell.cell_type == "markdown" and not (source.startswith("<details>")
                                                     and source.endswith("</details>")):
                problems.append(f"{name}, cell {index}: markdown under {title!r} that is not one "
                                f"folded <details> block: {source[:80]!r}")
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code" or not (index in in_section or ANSWER_CALL.search(cell.source)):
            continue
        for output in cell.get("outputs", []):
            shown = _visible(output)
            if shown:
                problems.append(f"{name}, cell {index}: an answer's output is visible unfolded: "
                                f"{shown[:120]!r} (run it inside dylam_np.figures.notebook.folded)")
    return problems


@pytest.mark.parametrize("path", [
    pytest.param(p, marks=pytest.mark.xfail(strict=True, reason=NOT_YET[p.name]))
    if p.name in NOT_YET else p for p in NOTEBOOKS], ids=[p.stem for p in NOTEBOOKS])
def test_no_answer_is_visible_before_the_student_asks(path):
    problems = answer_problems(path.name, nbformat.read(path, as_version=4))
    assert not problems, "\n".join(problems)


def _cell(kind, source, outputs=(), **metadata):
    if kind == "markdown":
        return nbformat.v4.new_markdown_cell(source, metadata=metadata)
    return nbformat.v4.new_code_cell(source, outputs=list(outputs), metadata=metadata)


def test_the_rules_catch_each_leak():
    shut = dict.fromkeys(COLLAPSED, True)
    stream = lambda text: nbformat.v4.new_output("stream", name="stdout", text=text)  # noqa: E731
    folded = nbformat.v4.new_output("display_data", data={
        "text/markdown": "<details><summary>x</summary>\n\n```text\n0.95\n```\n</details>",
        "text/plain": "<IPython.core.display.Markdown object>"})
    good = [_cell("markdown", "## Exercises\n1. ..."),
            _cell("markdown", "## Solutions and answers\nThey give it away.", **shut),
            _cell("code", "attempt(check_x, solution)", [stream("check_x: passed on 5 random cases\n")]),
            _cell("markdown", "<details><summary>Answer 1</summary>\n\n0.95\n</details>"),
            _cell("code", "with folded():\n    answers.exercise_1()", [folded]),
            _cell("markdown", "## Another chapter section"),
            _cell("code", "print(0.5)", [stream("0.5\n")])]
    assert answer_sections(nbformat.v4.new_notebook(cells=good)) == [(1, [2, 3, 4])]
    assert answer_problems("nb", nbformat.v4.new_notebook(cells=good)) == []

    def planted(index, cell):
        cells = list(good)
        cells[index] = cell
        return answer_problems("nb", nbformat.v4.new_notebook(cells=cells))

    assert "is not collapsed" in planted(1, _cell("markdown", "## Solutions and answers"))[0]
    assert "is not collapsed" in planted(1, _cell("markdown", "## Solutions and answers",
                                                  **{"jp-MarkdownHeadingCollapsed": True}))[0]
    assert "visible unfolded" in planted(4, _cell("code", "answers.exercise_1();",
                                                  [stream("best: 0.95\n")]))[0]
    assert "not one folded" in planted(3, _cell("markdown", "The answer is 0.95."))[0]
    # a worked answer run outside an answer section is held to the same rule
    assert "visible unfolded" in planted(6, _cell("code", "answers.exercise_2()",
                                                  [stream("0.5\n")]))[0]


def test_folded_holds_back_prints_tables_and_figures_and_shows_them_folded():
    """``folded`` in a real kernel: one Markdown ``<details>`` with the printed lines and the
    table, one HTML ``<details>`` with the figure, nothing unfolded; and a failing block prints
    what it printed, unfolded, before the error."""
    pytest.importorskip("nbclient")
    execute_script = load_execute_script()
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "from matplotlib.figure import Figure\n"
        "from dylam_np.figures.notebook import folded, show\n"
        "from dylam_np.figures.tables import Table\n"
        "from IPython.display import display\n"
        "def draw(out_path=None):\n"
        "    fig = Figure(figsize=(3, 2)); fig.subplots().plot([0, 1], [1, 2]); return fig\n"
        "with folded('Answer 1'):\n"
        "    print('best: 0.95')\n"
        "    display(Table(['a', 'b'], [['x', '0.25']]))\n"
        "    show(draw)\n"
        "try:\n"
        "    with folded():\n"
        "        print('before the error 0.5')\n"
        "        raise ValueError('boom')\n"
        "except ValueError:\n"
        "    pass")])
    with tempfile.TemporaryDirectory() as kernels:
        execute_script.run(nb, execute_script.write_kernel_spec(kernels), 120)
    outputs = nb.cells[0].outputs
    kinds = [sorted(out.get("data", {})) or out["output_type"] for out in outputs]
    assert kinds == [["text/markdown", "text/plain"], ["text/html", "text/plain"], "stream"], kinds
    markdown, html = outputs[0]["data"]["text/markdown"], outputs[1]["data"]["text/html"]
    assert markdown.startswith("<details><summary>Answer 1</summary>") and markdown.endswith("</details>")
    assert "best: 0.95" in markdown and "| x | 0.25 |" in markdown
    assert html.startswith("<details><summary>Answer 1: the figure</summary><img src=\"data:image/png;base64,")
    assert [_visible(out) for out in outputs[:2]] == ["", ""]
    assert outputs[2]["text"] == "before the error 0.5\n"


# --------------------------------------------------------------------------- hints
#: A hint: from "*Hint:*" (or "**Hint:**", "Hint:") to the end of its paragraph or list item.
HINT = re.compile(r"\*{0,2}Hints?:?\*{0,2}:?\s*(.*?)(?=\n\s*\n|\n\s*\d+\.\s|\n\s*[-*]\s|\Z)",
                  re.S | re.I)
#: A number an answer may state: a decimal, or an integer of three digits or more, with at
#: least two significant digits (0.95, -23.0, 146, 0.733; not the round thresholds and
#: settings a hint names, 0.5, 0.9, 100, 300); references such as "Eq. 4.5", "Eqs. 4.6 and
#: 4.7", "Table 3", "errata 7" or "Section 5.1.2" are not answers.
NUMBER = re.compile(r"(?<![\w.])-?(?:\d+\.\d+(?:e-?\d+)?|\d{3,}(?:,\d{3})*)(?![\w])")
REFERENCE = re.compile(r"(?:Eqs?\.|Equations?|Algorithms?|Tables?|Fig(?:ure)?s?\.?|Sections?|"
                       r"§|errata|entry|entries|Theorem|cell|chapter|ch)"
                       r"(?:[\s\d.,\-–]|and|or|to)*$", re.I)


def _significant(token):
    """How many significant digits ``token`` has (leading and trailing zeros not counted)."""
    digits = re.sub(r"e-?\d+$", "", token).lstrip("-").replace(",", "").replace(".", "")
    return len(digits.strip("0"))


def _numbers(text):
    """The answer-like numbers of ``text``, as floats (references left out)."""
    found = set()
    for m in NUMBER.finditer(text):
        if (_significant(m.group()) < 2
                or REFERENCE.search(text[max(0, m.start() - 40):m.start()])):
            continue
        try:
            found.add(float(m.group().replace(",", "")))
        except ValueError:
            pass
    return found


def _answer_texts(nb):
    """Everything an answer section holds: its markdown and its code cells' outputs, and
    the outputs of any cell that runs a worked answer."""
    texts = []
    in_section = {i for _, cells in answer_sections(nb) for i in cells}
    for index, cell in enumerate(nb.cells):
        if index in in_section and cell.cell_type == "markdown":
            texts.append(cell.source)
        if cell.cell_type == "code" and (index in in_section or ANSWER_CALL.search(cell.source)):
            for out in cell.get("outputs", []):
                data = out.get("data", {})
                texts.append(out.get("text", "") + "".join(
                    v if isinstance(v, str) else "".join(v)
                    for k, v in data.items() if k in ("text/markdown", "text/plain")))
    return texts


def hint_problems(name, nb):
    """One message per hint (outside the answer sections) that states a number one of the
    notebook's answers states."""
    answers = set().union(*map(_numbers, _answer_texts(nb))) if answer_sections(nb) else set()
    in_section = {i for _, cells in answer_sections(nb) for i in cells}
    problems = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown" or index in in_section:
            continue
        hints = HINT.findall(cell.source)
        question = HINT.sub("", cell.source)  # the exercises' own statements
        given = _numbers(question)
        for hint in hints:
            # a number the question gives, or a setting the hint tells to run with (in a
            # code span: `gamma=0.5`), is not an answer given away
            stated = _numbers(re.sub(r"`[^`]*`", " ", hint))
            leaked = sorted(stated & answers - given)
            if leaked:
                problems.append(f"{name}, cell {index}: a hint states an answer's number "
                                f"{', '.join(f'{x:g}' for x in leaked)}: {hint[:100]!r}")
    return problems


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_no_hint_states_an_answers_number(path):
    problems = hint_problems(path.name, nbformat.read(path, as_version=4))
    assert not problems, "\n".join(problems)


def test_the_hint_rule_catches_a_leak_and_spares_references():
    shut = dict.fromkeys(COLLAPSED, True)
    answer = _cell("markdown", "<details><summary>Answer 1</summary>\n\nIt is 0.733, "
                               "about 146 steps.\n</details>")
    def nb(hint):
        return nbformat.v4.new_notebook(cells=[
            _cell("markdown", f"## Exercises\n1. Find it.\n   *Hint:* {hint}\n2. Next."),
            _cell("markdown", "## Answers", **shut), answer])
    assert hint_problems("nb", nb("use Eq. 4.5 and Table 3 (errata 7); 0.5 is a start")) == []
    assert "0.733" in hint_problems("nb", nb("the weight ends near 0.733"))[0]
    assert "146" in hint_problems("nb", nb("about 146 steps"))[0]
    assert hint_problems("nb", nb("compare with Fig. 146")) == []
