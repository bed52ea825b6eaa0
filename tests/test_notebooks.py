"""The notebooks are tests, and they are committed executed; the equation map is checked too.

Execution. Every ``notebooks/*.ipynb`` runs top to bottom in a fresh kernel, on a copy held in
memory (the committed file is not touched), exactly as ``notebooks/execute.py`` runs it: a
kernel of *this* interpreter (``sys.executable``) through a temporary kernelspec, with the
repository root as working directory. Each notebook asserts the numeric identities it shows, so a
clean run is a test of the library.

Committed state. A reader of the repository sees the committed outputs, so they must be real
and current. Each notebook must be committed from one top-to-bottom run (execution counts 1, 2,
3, ... and no error output), with the hash of its code cells that ``execute.py`` recorded equal
to the current one (else it is *stale*: code changed after the outputs were made), without
absolute paths of this machine in its outputs, and under 1.5 MB.

Numbers in outputs. A fresh run must reproduce the committed outputs number for number
(``compare_outputs``): per code cell the same kinds of output (figures count by their MIME types);
per output the same text once every number is masked; then the same numbers, token by token,
compared as strings, so a changed number fails with the notebook, the cell, the old and the new
number. Every notebook is seeded, and a fresh run on one machine reproduces every digit however
many BLAS threads the kernel has (the training loops fix theirs, ``dylam_np/core/blas.py``), so exact
is the rule. Two cell tags are the only exceptions, and each is narrow:

* ``cpu-dependent``: the cell's numbers are printed, not compared (its words are), because
  another CPU's BLAS kernel or thread count would change them: a network trained in the
  notebook, the rounding error of a finite-difference check. Its source opens with a comment
  ``# cpu-dependent: <why>``, it asserts what holds on any machine (``cpu_dependent_problems``),
  and the prose may quote none of its printed numbers (``computed_numbers`` leaves them out).
  ``tools/blas_matrix.py`` runs these tests under several kernels and thread counts; a cell
  whose numbers moved there is either tagged or rewritten to print what cannot move.
* ``machine-facts``: the cell's numbers are not compared (its words are): timings, rates,
  memory, versions, dates. The tag is honest only if the cell's source asks the machine (a clock,
  the platform, a version or a memory call) and every number of its outputs sits beside a unit
  (s, ms, steps/s, MB, ...) or is part of a version or a date (``machine_facts_problems``, checked
  on every committed notebook).

Every other number is one no CPU or BLAS build changes (exact arithmetic, a closed form, a
number read from docs/data, a result rounded far above its rounding error), so a planted bug
that changes one still fails here. Other library versions can move digits too:
``constraints.txt`` pins the versions the committed outputs were made with. The fix for a failure
of this paragraph is ``python notebooks/execute.py NAME`` and a commit of the result.

Numbers in prose. A result the markdown gives as a decimal, a percentage or a count of steps in
k or M (``prose_numbers``; displayed equations, code, headings and citations such as "Eq. 4.5"
or "Sections 6.1-6.5" hold none) must be printed by a code cell of the same notebook or written
in one of its ``assert`` statements, to the precision the prose gives it (``is_computed``: "0.58"
needs a number printed to two decimals or more within 0.005 of it; "450k" one within 500 of
450,000; a percentage a percentage), unless ``PROSE_ALLOWED`` lists it with the reason it may
stand. So when a re-run changes an output that the prose quotes, the prose fails too. Plain
integers (iterations, seeds) are not searched for: a notebook asserts those its prose quotes.

Equation map. ``docs/equations.md``: every numbered equation of Chapters 2 and 4 (2.1-2.14,
4.1-4.13), every algorithm (1-4) and every theorem must be cited both there and in the markdown
of at least one notebook; every ``dylam_np.`` / ``envs.`` name it lists must exist; every
notebook section it points to must exist.
"""
import ast
import importlib
import importlib.util
import itertools
import math
import re
import sys
from pathlib import Path

import pytest

from tests.execute_script import load as load_execute_script

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
EQUATIONS_MD = ROOT / "docs" / "equations.md"
IDS = [p.stem for p in NOTEBOOKS]


execute_script = load_execute_script()  # notebooks/execute.py: how a notebook is run

#: Whole-notebook deadlines in seconds: a guard against hangs, far above the normal run time
#: (each notebook takes seconds to tens of seconds), not a speed test.
DEADLINE = {"ch5_experiments.ipynb": 300}
DEFAULT_DEADLINE = 240
MAX_BYTES = 1_500_000
RERUN = "re-run `python notebooks/execute.py {stem}` and commit the notebook"

#: Everything the thesis numbers in Chapters 2 and 4.
EQUATIONS = [f"2.{i}" for i in range(1, 15)] + [f"4.{i}" for i in range(1, 14)]
ALGORITHMS = ["1", "2", "3", "4"]
THEOREMS = ["2.4.1", "4.1.1", "4.2.1"]


# ------------------------------------------------------------------------------ execution

@pytest.fixture(scope="session")
def kernel_spec_manager(tmp_path_factory):
    """``execute.py``'s kernelspec (``sys.executable``), written to a temporary directory."""
    return execute_script.write_kernel_spec(tmp_path_factory.mktemp("kernels"))


@pytest.fixture(scope="session")
def fresh_runs():
    """Notebooks executed during this session, by file name: the executed copy or the error."""
    return {}


def _cell_error_report(err):
    """The failing cell's source and the traceback, without colour codes, short enough to read."""
    return re.sub(r"\x1b\[[0-9;]*m", "", str(err))[-6000:]


def _fresh_run(path, kernel_spec_manager, fresh_runs):
    """Execute a copy of the notebook at ``path`` once per session; return it (or fail)."""
    if path.name not in fresh_runs:
        nb = nbformat.read(path, as_version=4)  # a copy in memory: the file stays as committed
        deadline_s = DEADLINE.get(path.name, DEFAULT_DEADLINE)
        try:
            elapsed = execute_script.run(nb, kernel_spec_manager, deadline_s)
            fresh_runs[path.name] = nb
            print(f"{path.name}: executed in {elapsed:.1f} s")
        except nbclient.exceptions.CellTimeoutError as err:
            fresh_runs[path.name] = f"{path.name} passed its {deadline_s} s deadline:\n{err}"
        except nbclient.exceptions.CellExecutionError as err:
            fresh_runs[path.name] = f"{path.name} failed:\n{_cell_error_report(err)}"
    result = fresh_runs[path.name]
    if isinstance(result, str):
        pytest.fail(result, pytrace=False)
    return result


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_notebook_runs(path, kernel_spec_manager, fresh_runs):
    _fresh_run(path, kernel_spec_manager, fresh_runs)


def test_kernel_runs_this_interpreter_in_the_repository_root(kernel_spec_manager):
    """The notebooks' kernel is ``sys.executable`` (not whatever "python3" points at), its
    working directory is the repository root, and a failing cell fails the run."""
    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("import os, sys\nprint(sys.executable)\nprint(os.getcwd())"),
    ])
    execute_script.run(nb, kernel_spec_manager, 60)
    lines = nb.cells[0].outputs[0]["text"].splitlines()
    assert Path(lines[0]).resolve() == Path(sys.executable).resolve()
    assert Path(lines[1]).resolve() == ROOT
    failing = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("assert 1 == 2, 'boom'")])
    with pytest.raises(nbclient.exceptions.CellExecutionError, match="boom"):
        execute_script.run(failing, kernel_spec_manager, 60)


def test_there_is_a_notebook_per_chapter():
    names = [p.name for p in NOTEBOOKS]
    for chapter in range(1, 7):
        assert any(n.startswith(f"ch{chapter}_") for n in names), (chapter, names)


# ------------------------------------------------------------------------------ committed state

@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_notebook_is_committed_executed(path):
    """One top-to-bottom run, every code cell executed in order, no error, some output."""
    nb = nbformat.read(path, as_version=4)
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    counts = [cell.get("execution_count") for cell in code]
    assert counts == list(range(1, len(code) + 1)), (
        f"{path.name} is not one clean top-to-bottom run (execution counts {counts}); "
        + RERUN.format(stem=path.stem))
    errors = [i for i, cell in enumerate(nb.cells)
              for out in cell.get("outputs", []) if out.get("output_type") == "error"]
    assert not errors, f"{path.name}: error outputs in cells {errors}; " + RERUN.format(stem=path.stem)
    assert any(cell.get("outputs") for cell in code), f"{path.name} has no outputs; " + RERUN.format(
        stem=path.stem)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_notebook_records_what_its_outputs_were_made_with(path):
    """``execute.py`` writes the versions and the BLAS of the run into the metadata, so a reader
    can rebuild the environment (``constraints.txt``) and knows which kernel the numbers are of."""
    made = nbformat.read(path, as_version=4).metadata.get("dylam_np", {}).get("made_with", {})
    missing = [k for k in ("python", *execute_script.PACKAGES, "blas") if not made.get(k)]
    assert not missing, f"{path.name}: no {missing} in metadata.dylam_np.made_with; {RERUN.format(stem=path.stem)}"
    assert {"blas", "version", "kernel", "threads"} <= set(made["blas"]), made["blas"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_notebook_outputs_are_not_stale(path):
    """The code cells are the ones that made the outputs (the hash ``execute.py`` recorded)."""
    nb = nbformat.read(path, as_version=4)
    recorded = execute_script.recorded_sha256(nb)
    assert recorded is not None, (f"{path.name} was not written by notebooks/execute.py (no "
                                  "metadata.dylam_np.code_sha256); " + RERUN.format(stem=path.stem))
    assert recorded == execute_script.code_sha256(nb), (
        f"{path.name} is stale: its code cells changed after its outputs were made; "
        + RERUN.format(stem=path.stem))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_notebook_outputs_name_no_path_of_this_machine(path):
    leaked = execute_script.machine_paths(nbformat.read(path, as_version=4))
    assert not leaked, f"{path.name}: outputs mention {leaked}; print relative paths"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_notebook_file_is_small(path):
    size = path.stat().st_size
    assert size < MAX_BYTES, (f"{path.name} is {size / 1e6:.2f} MB; lower the figures' dpi or "
                              "their number")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_first_cell_says_how_long_the_notebook_takes(path):
    first = nbformat.read(path, as_version=4).cells[0]
    assert first.cell_type == "markdown" and re.search(r"\b(seconds?|minutes?)\b", first.source), (
        f"{path.name}: the first cell should say how long the notebook takes to run")


def test_chapter_5_draws_its_results_from_the_shipped_data():
    """Chapter 5's results come from the summaries committed in ``docs/data`` (so the notebook
    runs on a fresh clone), never from run directories under ``runs/`` (which are not
    committed) and never from the images of ``docs/figures``."""
    nb = nbformat.read(NOTEBOOK_DIR / "ch5_experiments.ipynb", as_version=4)
    code = "\n".join(cell.source for cell in nb.cells if cell.cell_type == "code")
    assert 'Path("docs/data")' in code and (ROOT / "docs" / "data" / "ppo_lunar").is_dir()
    assert "runs/" not in code, "ch5's code reads a run directory under runs/"
    assert "docs/figures" not in code, "ch5's code reads images from docs/figures"
    arms = re.findall(r'arm\("(\w+)", "([\w-]+)"', code)  # arm(group, name): docs/data/group/name__*
    assert len(arms) >= 6, arms
    for group, name in arms:                                 # every arm it draws is shipped
        assert list((ROOT / "docs" / "data" / group).glob(f"{name}__*")), (group, name)


def test_chapter_5_has_a_section_for_every_result_of_the_thesis():
    """Figs. 7-19 and Tables 1-3 each have a heading of their own in ch5 (several may share
    one, as "Tables 2 and 3" or "Figs. 10 and 11"), followed by a code cell that draws or prints it."""
    nb = nbformat.read(NOTEBOOK_DIR / "ch5_experiments.ipynb", as_version=4)
    found = set()
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown" or not cell.source.startswith("## "):
            continue
        title = cell.source.splitlines()[0]
        numbers = {("Fig.", int(n)) for n in re.findall(r"Figs?\. (\d+)", title)}
        numbers |= {("Fig.", int(n)) for n in re.findall(r"Figs\. \d+ and (\d+)", title)}
        numbers |= {("Table", int(n)) for n in re.findall(r"Tables? (\d+)(?: and \d+)?", title)}
        numbers |= {("Table", int(n)) for n in re.findall(r"Tables \d+ and (\d+)", title)}
        following = next((c for c in nb.cells[i + 1:] if c.cell_type == "code"), None)
        if numbers and following is not None and following.outputs:
            found |= numbers
    wanted = {("Fig.", n) for n in range(7, 20)} | {("Table", n) for n in (1, 2, 3)}
    assert not wanted - found, f"ch5 has no section for {sorted(wanted - found)}"


def test_the_hash_covers_code_cells_only():
    cells = [nbformat.v4.new_markdown_cell("# text"), nbformat.v4.new_code_cell("x = 1")]
    nb = nbformat.v4.new_notebook(cells=cells)
    before = execute_script.code_sha256(nb)
    nb.cells[0].source = "# other text"
    nb.cells[1].outputs = [nbformat.v4.new_output("stream", name="stdout", text="1")]
    assert execute_script.code_sha256(nb) == before        # markdown and outputs do not count
    assert execute_script.status(nb) == "unexecuted"
    nb.metadata["dylam_np"] = {"code_sha256": before}
    assert execute_script.status(nb) == "ok"
    nb.cells[1].source = "x = 2"
    assert execute_script.code_sha256(nb) != before and execute_script.status(nb) == "stale"
    nb.cells[1].source = "x = 1"
    nb.cells.append(nbformat.v4.new_code_cell(""))          # even an empty new cell counts
    assert execute_script.status(nb) == "stale"


def test_execute_script_resolves_chapter_names():
    assert execute_script.resolve(["ch2"]) == [NOTEBOOK_DIR / "ch2_background.ipynb"]
    assert execute_script.resolve(["ch3_related_work.ipynb"]) == [NOTEBOOK_DIR / "ch3_related_work.ipynb"]
    assert execute_script.resolve([]) == NOTEBOOKS
    with pytest.raises(SystemExit, match="names 0 notebooks"):
        execute_script.resolve(["ch9"])


# ------------------------------------------------------------------------------ numbers in outputs

#: A number of an output, as the comparison sees it: a memory address, a signed decimal with an
#: optional exponent, nan or inf. "lambda_2" holds the number 2; "2/3" the numbers 2 and 3.
_NUMBER = re.compile(r"0x[0-9a-fA-F]+|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|\bnan\b|\binf\b")

#: Cell tag: another CPU's BLAS would change this cell's numbers; they are printed, not compared,
#: and the prose may not quote them. ``cpu_dependent_problems`` checks the reason and the asserts.
CPU_DEPENDENT = "cpu-dependent"
#: A call that asserts (``gradcheck.check_grads``, an exercise's ``check_*``): it raises on failure.
_CHECKER = re.compile(r"(\w+\.)*check_\w+$")
#: The first line of a cpu-dependent cell: the reason, in words.
_CPU_REASON = re.compile(r"# cpu-dependent: \S.{20,}")
#: Cell tag: this cell prints facts of the machine (timings, rates, memory, versions, dates); its
#: numbers are not compared. ``machine_facts_problems`` checks the tag is used for nothing else.
MACHINE_FACTS = "machine-facts"
#: What a machine-facts cell's source must ask the machine: a clock, the platform, a version, memory.
_MACHINE_QUERY = re.compile(r"\b(?:time\.\w+|perf_counter|process_time|platform\.\w+|sys\.version"
                            r"|__version__|importlib\.metadata|datetime|psutil|resource\.getrusage"
                            r"|tracemalloc|os\.cpu_count)")
#: What each number of its outputs must be: beside a unit of time, rate or memory, or in a version
#: (1.26.4) or a date (2026-12-17).
_MACHINE_FACT = re.compile(
    r"(?:\d{1,3}(?:,\d{3})+(?:\.\d+)?|\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"            # a number
    r"\s?(?:steps/s|it/s|episodes/s|/s|ms|µs|us|ns|s|min|h|[kMG]i?B|B)(?![\w/])"     # and its unit
    r"|\b\d+\.\d+\.\d+\w*"                                                       # a version
    r"|\b\d{4}-\d{2}-\d{2}(?:[T ]\d{2}:\d{2}(?::\d{2})?)?")                          # a date


def cell_outputs(nb):
    """Per code cell of ``nb``: its index in ``nb.cells``, its tags and its outputs as
    ``[(kind, text)]``. Consecutive stream outputs are merged (the kernel may split one print
    across several); a display's text is its text/plain and text/markdown (a Markdown table has
    its numbers only there); a figure counts by its MIME types, not its pixels."""
    cells = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        outs = []
        for out in cell.get("outputs", []):
            kind = out["output_type"]
            if kind == "stream":
                kind = f"stream {out['name']}"
                if outs and outs[-1][0] == kind:
                    outs[-1] = (kind, outs[-1][1] + out["text"])
                else:
                    outs.append((kind, out["text"]))
            elif kind in ("display_data", "execute_result"):
                data = out.get("data", {})
                text = "\n".join(data[m] for m in ("text/plain", "text/markdown") if m in data)
                outs.append((f"{kind} {sorted(data)}", text))
            else:
                outs.append((kind, "\n".join(out.get("traceback", []))))
        cells.append((index, set(cell.get("metadata", {}).get("tags", [])), outs))
    return cells


def _mask(text, loose=False):
    """``text`` with every number replaced by "#" (and, if ``loose``, without spaces or tabs)."""
    masked = _NUMBER.sub("#", text)
    return re.sub(r"[ \t]+", "", masked) if loose else masked


def compare_outputs(name, committed, fresh):
    """The differences between notebook ``name``'s committed outputs and a fresh run's, one
    message each naming the cell and what changed, and the count of numbers compared.

    Per output, the text with its numbers masked must be identical, and then the numbers, token
    by token, as strings (exactly); not at all in a cell tagged ``machine-facts`` or
    ``cpu-dependent``.
    """
    old_cells, new_cells = cell_outputs(committed), cell_outputs(fresh)
    if len(old_cells) != len(new_cells):
        return [f"{name}: {len(old_cells)} code cells committed, {len(new_cells)} fresh"], 0
    problems, compared = [], 0
    for (index, tags, old), (_, _, new) in zip(old_cells, new_cells):
        where = f"{name}, cell {index} (In [{committed.cells[index].get('execution_count')}])"
        if [kind for kind, _ in old] != [kind for kind, _ in new]:
            problems.append(f"{where}: outputs {[k for k, _ in old]} committed, "
                            f"{[k for k, _ in new]} in the fresh run")
            continue
        loose = CPU_DEPENDENT in tags  # a longer number may re-align an array's columns
        for (kind, old_text), (_, new_text) in zip(old, new):
            old_lines, new_lines = old_text.splitlines(), new_text.splitlines()
            if _mask(old_text, loose) != _mask(new_text, loose):
                changed = next(((o, n) for o, n in itertools.zip_longest(old_lines, new_lines,
                                                                          fillvalue="")
                                if _mask(o, loose) != _mask(n, loose)), (old_text, new_text))
                problems.append(f"{where} ({kind}): the text changed beyond its numbers: "
                                f"committed {changed[0]!r}, fresh {changed[1]!r}")
                continue
            if tags & {MACHINE_FACTS, CPU_DEPENDENT}:
                continue
            for old_line, new_line in zip(old_lines, new_lines):
                for o, n in zip(_NUMBER.findall(old_line), _NUMBER.findall(new_line)):
                    compared += 1
                    if o != n:
                        problems.append(f"{where}: {o} became {n} in {old_line.strip()!r}")
    return problems, compared


def machine_facts_problems(name, nb):
    """Cells tagged ``machine-facts`` that are not only machine facts: whose source asks the
    machine nothing (no clock, platform, version or memory call), or whose outputs hold a number
    that is not beside a unit (s, ms, steps/s, MB, ...) nor part of a version or a date."""
    problems = []
    for index, tags, outs in cell_outputs(nb):
        if MACHINE_FACTS not in tags:
            continue
        if not _MACHINE_QUERY.search(nb.cells[index].source):
            problems.append(f"{name}, cell {index}: tagged {MACHINE_FACTS} but asks the machine "
                            "nothing (no clock, platform, version or memory call)")
        for _, text in outs:
            for line in text.splitlines():
                left = _NUMBER.findall(_MACHINE_FACT.sub(" ", line))
                if left:
                    problems.append(f"{name}, cell {index}: tagged {MACHINE_FACTS}, but {left} in "
                                    f"{line.strip()!r} is no timing, rate, memory, version or date")
    return problems


def cpu_dependent_problems(name, nb):
    """Cells tagged ``cpu-dependent`` whose source does not open with ``# cpu-dependent: <why>``
    or asserts nothing: a loose comparison must say why it is loose and check what holds on any
    machine."""
    problems = []
    for index, tags, _ in cell_outputs(nb):
        if CPU_DEPENDENT not in tags:
            continue
        source = nb.cells[index].source
        if not _CPU_REASON.match(source.splitlines()[0] if source else ""):
            problems.append(f"{name}, cell {index}: tagged {CPU_DEPENDENT}, but its first line "
                            "is not '# cpu-dependent: <why>'")
        if not any(isinstance(node, ast.Assert) or (isinstance(node, ast.Call) and _CHECKER.match(
                ast.unparse(node.func))) for node in ast.walk(ast.parse(_python(source)))):
            problems.append(f"{name}, cell {index}: tagged {CPU_DEPENDENT}, but it asserts "
                            "nothing that holds on any machine")
    return problems


def _python(source):
    """A cell's source as Python: IPython magics blanked, digit separators dropped."""
    code = "\n".join("" if line.lstrip().startswith(("%", "!")) else line
                     for line in source.splitlines())
    return re.sub(r"(?<=\d)_(?=\d)", "", code)


def _notebook(*cells):
    """A small executed notebook: one code cell per ``(source, [stdout texts], tags)``."""
    return nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        source, metadata={"tags": list(tags)}, execution_count=i + 1,
        outputs=[nbformat.v4.new_output("stream", name="stdout", text=t) for t in texts])
        for i, (source, texts, tags) in enumerate(cells)])


def test_compare_outputs_names_the_cell_and_both_numbers():
    def run(first, second="loss 0.25\n", tags=()):
        return _notebook(("x", first, tags), ("y", [second], ()))

    committed = run(["reached 200 in 2/3 seeds;", " final 159.9\n"])   # one print, split
    assert compare_outputs("nb", committed, run(["reached 200 in 2/3 seeds; final 159.9\n"])) == ([], 5)
    problems, _ = compare_outputs("nb", committed, run(["reached 200 in 3/3 seeds; final 159.9\n"],
                                                       "loss 0.26\n"))
    assert problems == ["nb, cell 0 (In [1]): 2 became 3 in 'reached 200 in 2/3 seeds; final 159.9'",
                        "nb, cell 1 (In [2]): 0.25 became 0.26 in 'loss 0.25'"]
    problems, _ = compare_outputs("nb", committed, run(["reached 200 in 2/3 runs; final 159.9\n"]))
    assert len(problems) == 1 and "the text changed beyond its numbers" in problems[0]
    # cpu-dependent: the numbers may move, and the spaces with them; the words may not
    trained = run(["weights [ 0.1 -0.2]\n"], tags=[CPU_DEPENDENT])
    assert compare_outputs("nb", trained, run(["weights [ 0.1034 -0.2]\n"], tags=[CPU_DEPENDENT]))[0] == []
    assert compare_outputs("nb", trained, run(["lambda [ 0.1 -0.2]\n"], tags=[CPU_DEPENDENT]))[0] != []
    assert compare_outputs("nb", run(["[ 0.1 -0.2]\n"]), run(["[ 0.10000000001 -0.2]\n"]))[0] != []
    # machine facts: the numbers are not compared, the words still are
    timed = run(["1234 steps/s\n"], tags=[MACHINE_FACTS])
    assert compare_outputs("nb", timed, run(["987 steps/s\n"], tags=[MACHINE_FACTS]))[0] == []
    assert compare_outputs("nb", timed, run(["987 steps\n"], tags=[MACHINE_FACTS]))[0] != []


def test_a_cpu_dependent_cell_says_why_and_asserts_what_holds_anywhere():
    def cell(source):
        return _notebook((source, ["loss 0.25\n"], [CPU_DEPENDENT]))

    good = "# cpu-dependent: a network trained here; its floats follow the BLAS kernel\nassert x > 0"
    assert cpu_dependent_problems("nb", cell(good)) == []
    assert "asserts nothing" in cpu_dependent_problems("nb", cell(good.split("\n")[0] + "\nx"))[0]
    assert cpu_dependent_problems("nb", cell(good.split("\n")[0] + "\ngradcheck.check_grads(x)")) == []
    assert "first line" in cpu_dependent_problems("nb", cell("assert x > 0"))[0]
    computed = computed_numbers(_notebook(("assert abs(w - 0.5) < 0.1", ["w 0.4981\n"],
                                           [CPU_DEPENDENT])))
    assert is_computed("0.5", computed) and not is_computed("0.498", computed)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_cpu_dependent_cells_say_why_and_assert(path):
    problems = cpu_dependent_problems(path.name, nbformat.read(path, as_version=4))
    assert not problems, "\n".join(problems)


def test_machine_facts_are_only_timings_rates_memory_versions_and_dates():
    def cell(source, text):
        return _notebook((source, [text], [MACHINE_FACTS]))

    clock = "t0 = time.perf_counter()\n..."
    assert machine_facts_problems("nb", cell(
        clock, "1,234.5 steps/s, 0.8 s, 12 MB; numpy 1.26.4 on 2026-12-17\n")) == []
    assert machine_facts_problems("nb", cell(clock, "0.8 s; final return 159.9\n")) == [
        "nb, cell 0: tagged machine-facts, but ['159.9'] in '0.8 s; final return 159.9' is no "
        "timing, rate, memory, version or date"]
    assert "asks the machine nothing" in machine_facts_problems("nb", cell("print(run())", "0.8 s"))[0]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_machine_facts_tag_marks_only_machine_facts(path):
    problems = machine_facts_problems(path.name, nbformat.read(path, as_version=4))
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_fresh_outputs_match_the_committed_ones_number_for_number(path, kernel_spec_manager,
                                                                   fresh_runs):
    """A fresh run reproduces every number of the committed outputs: exactly, but in cells tagged
    ``cpu-dependent`` or ``machine-facts`` (not compared)."""
    fresh = _fresh_run(path, kernel_spec_manager, fresh_runs)
    problems, compared = compare_outputs(path.name, nbformat.read(path, as_version=4), fresh)
    print(f"{path.name}: {compared} numbers compared")
    assert not problems, (
        f"{len(problems)} differences between {path.name}'s committed outputs and a fresh run (the "
        "library changed since they were made, or something is not seeded):\n"
        + "\n".join(problems[:20]) + "\n" + RERUN.format(stem=path.stem)
        + ", then check that its prose still says what its outputs say")


# ------------------------------------------------------------------------------ numbers in prose

#: A number of the prose that looks like a result: a decimal (0.58, 1,234.5), a percentage (80%,
#: 68\%) or a count in thousands or millions (450k, 1M); not a piece of a dotted label (5.2.5).
#: Group 1 is the number, group 2 its suffix.
_PROSE_NUMBER = re.compile(r"(?<![\w.,])(\d{1,3}(?:,\d{3})+(?:\.\d+)?|\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)"
                           r"(\s?\\?%|[kM]\b)?(?![\w.]*\d)")
_LABEL = r"\(?\d+(?:\.\d+)*[a-z]?\)?"
#: A citation of the thesis's numbered things: "Eq. 4.5", "Eqs. (2.9), (2.10) and (2.11)",
#: "Sections 6.1-6.5", "Figs. 10 and 11", "errata entries 37-39". Its numbers are labels.
_CITATION = re.compile(rf"\b(?:Eqs?\.|Equations?|Sections?|Theorems?|Tables?|Figs?\.|Figures?"
                       rf"|Algorithms?|Chapters?|entry|entries|items?)\s*{_LABEL}"
                       rf"(?:\s*(?:,|-|–|and|or|to)\s*{_LABEL})*")
#: A section number opening a table cell or a line, "| 4.3 Algorithmic adaptation |": a label.
_SECTION_LABEL = re.compile(r"(^|\|)\s*\d+(?:\.\d+)+(?=\s+[A-Z])")
#: A number of an output or of an assert: group 1 the integer part (maybe with thousands
#: separators), 2 the decimals, 3 the exponent, 4 a suffix (%, k, M).
_VALUE = re.compile(r"(?<![\w.])(\d{1,3}(?:,\d{3})+|\d+)(\.\d+)?(?:[eE]([-+]?\d+))?(\s?%|[kM]\b)?")
_SCALE = {"": 1, "%": 1, "k": 1e3, "M": 1e6}

#: Result-like numbers of a notebook's prose that none of its outputs or asserts holds, each with
#: the reason it may stand: the thesis's own values, quoted, or what a question asks for (a value
#: is allowed wherever the notebook writes it). Every other decimal, percentage or k/M count of the
#: prose must be printed by a code cell of the same notebook, or asserted by one, to the precision
#: the prose gives it.
PROSE_ALLOWED = {
    "ch2_background.ipynb": {
        "1%": "exercise 4's target for the soft update, a question, not a result",
    },
    "appendix_e_ppo_kl_under_clipping.ipynb": {
        "0.00025": "Table 3's learning rate, as the thesis prints it",
    },
    "ch5_experiments.ipynb": {
        "8M": "the thesis's budget for Table 1, 3 seeds of 8M steps, as it reports it",
        "80%": "Section 6.1's cut in the spread of DDPG's policy loss by smoothing, as the thesis "
               "reports it",
    },
    "ch6_final_considerations.ipynb": {
        "80%": "Section 6.1's cut in the spread of DDPG's policy loss by smoothing, as the thesis "
               "reports it",
    },
}

#: Sections (by level-2 heading) whose prose is not checked: none.
PROSE_UNCHECKED_SECTIONS = {}


def _magnitude(integer, decimals, exponent, suffix):
    """(kind, value, resolution) of a number split by ``_PROSE_NUMBER`` or ``_VALUE``: kind "%"
    or "", the absolute value, and the unit of its last written digit."""
    suffix = (suffix or "").strip().lstrip("\\")
    digits = len(decimals) - 1 if decimals else 0
    scale = _SCALE[suffix] * 10.0 ** int(exponent or 0)
    value = float(integer.replace(",", "") + (decimals or ""))
    return ("%" if suffix == "%" else ""), value * scale, 10.0 ** -digits * scale


def prose_numbers(nb, unchecked_sections=()):
    """``(cell index, number as written, its line)`` for every result-like number of ``nb``'s
    markdown: decimals, percentages and k/M counts outside displayed equations, code, headings
    and citations, and outside the sections whose level-2 heading starts with one of
    ``unchecked_sections``."""
    found, section = [], ""
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown":
            continue
        text = re.sub(r"\$\$.*?\$\$|```.*?```", " ", cell.source, flags=re.S)
        text = re.sub(r"`[^`\n]*`", " ", text)
        for line in text.splitlines():
            heading = re.match(r"(#+)\s+(.*)", line)
            if heading:
                if len(heading.group(1)) <= 2:
                    section = heading.group(2)
                continue
            if section.startswith(tuple(unchecked_sections)):
                continue
            line = _SECTION_LABEL.sub(r"\1 ", _CITATION.sub(" ", line))
            for m in _PROSE_NUMBER.finditer(line):
                if m.group(2) or "." in m.group(1):
                    found.append((index, m.group(0).replace("\\", "").replace(" ", ""), line.strip()))
    return found


def computed_numbers(nb):
    """``(kind, value, resolution)`` of every number the code of ``nb`` prints (any output's
    text, but a ``cpu-dependent`` cell's) or asserts (the source of any ``assert`` statement,
    its message included)."""
    texts = [text for _, tags, outs in cell_outputs(nb) if CPU_DEPENDENT not in tags
             for _, text in outs]
    for cell in nb.cells:
        if cell.cell_type == "code":
            code = _python(cell.source)
            texts += [ast.get_source_segment(code, node) for node in ast.walk(ast.parse(code))
                      if isinstance(node, ast.Assert)]
    return {_magnitude(*m.groups()) for text in texts for m in _VALUE.finditer(text)}


def is_computed(number, computed):
    """Whether the prose's ``number`` ("0.58", "-18%", "450k") is among ``computed`` to the
    precision it is written with: same kind, a resolution at least as fine, and a value within
    half a unit of its last digit. Signs are not compared (prose says "falls by 18%")."""
    integer, decimals, exponent, suffix = re.fullmatch(
        r"[-+−]?(\d{1,3}(?:,\d{3})+|\d+)(\.\d+)?(?:[eE]([-+]?\d+))?(%|[kM])?", number).groups()
    kind, value, resolution = _magnitude(integer, decimals, exponent, suffix)
    slack = 1 + 1e-9
    return any(k == kind and res <= resolution * slack and abs(v - value) <= resolution / 2 * slack
               for k, v, res in computed)


def test_prose_numbers_and_their_precision():
    md = nbformat.v4.new_markdown_cell
    nb = nbformat.v4.new_notebook(cells=[
        md("## Results\nDyLam reached 200 in 2 of 3 seeds at about 450k steps (Section 5.2.3, Eqs. "
           "4.5-4.7), final 159.9; smoothing cuts the loss's spread by 18%, or $-68\\%$, and "
           "$\\tau = 0.995$ in `python -m x --tau 0.9`.\n$$x = 0.5 y \\tag{4.1}$$"),
        md("### 6.1 A sub-heading\nTheorems 4.1.1 and 4.2.1, Sections 6.1-6.5, Figs. 10 and 11; "
           "1,234.5\n| 4.3 Algorithmic adaptation | Algorithm 3 |"),
        md("## Fig. 18: not checked yet\nthe goal score 0.79\n### 6.2 still Fig. 18's section: 0.68")])
    found = [number for _, number, _ in prose_numbers(nb, ("Fig. 18",))]
    assert found == ["450k", "159.9", "18%", "68%", "0.995", "1,234.5"]
    computed = computed_numbers(_notebook(("assert f'{x:.0%}' == '-18%' and abs(y - 0.995) < 1e-12",
                                           ["final 159.94; ~447,596 and 450k\n"], ())))
    assert [is_computed(n, computed) for n in ("159.9", "18%", "0.995", "450k", "448k", "68%")] == [
        True, True, True, True, True, False]
    assert not is_computed("159.90", computed)      # finer than what is printed
    assert not is_computed("0.18", computed)        # a percentage is not a fraction
    assert not is_computed("447k", computed)        # 447,596 is 448k


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_prose_numbers_are_printed_or_asserted_by_the_code(path):
    """A result the prose gives as a decimal, a percentage or a k/M count is one a code cell of the
    same notebook prints or asserts (``is_computed``), or it is in ``PROSE_ALLOWED`` with a reason."""
    nb = nbformat.read(path, as_version=4)
    allowed = PROSE_ALLOWED.get(path.name, {})
    computed = computed_numbers(nb)
    found = prose_numbers(nb, PROSE_UNCHECKED_SECTIONS.get(path.name, ()))
    print(f"{path.name}: {len(found)} prose numbers, {sum(n in allowed for _, n, _ in found)} allowed")
    missing = [f"cell {index}: {number} in {line[:160]!r}" for index, number, line in found
               if number not in allowed and not is_computed(number, computed)]
    assert not missing, (f"{path.name}: {len(missing)} numbers of the prose are neither printed nor "
                         "asserted by its code (print them, assert them, or correct the prose):\n"
                         + "\n".join(missing))
    unused = set(allowed) - {number for _, number, _ in found}
    assert not unused, (f"PROSE_ALLOWED[{path.name!r}] lists what the prose no longer says: "
                        f"{sorted(unused)}")


# ------------------------------------------------------------------------------ citations

_EQ = re.compile(r"\b(?:Eqs?\.|Equations?)\s*((?:\(?\d\.\d{1,2}\)?(?:\s*(?:,|-|–|and|or|to)\s*)?)+)")
_ALG = re.compile(r"\bAlgorithms?\s+((?:\d(?:\s*(?:,|-|–|and|or)\s*)?)+)")
_THM = re.compile(r"\bTheorems?\s+((?:\d\.\d\.\d(?:\s*(?:,|and|or)\s*)?)+)")


def cited(text):
    """The equations, algorithms and theorems a text cites, as three sets of labels.

    "Eq. 2.8", "Eqs. 4.5-4.7", "Eqs. (2.9), (2.10) and (2.11)", "Algorithms 3 and 4",
    "Theorem 4.1.1". Only numbers written out count: a range names its two ends, not what
    lies between them, so a blanket "Eqs. 2.1-2.14" does not cover 2.2 to 2.13.
    """
    eqs = {m for g in _EQ.findall(text) for m in re.findall(r"\d\.\d{1,2}", g)}
    algs = {m for g in _ALG.findall(text) for m in re.findall(r"\d", g)}
    thms = {m for g in _THM.findall(text) for m in re.findall(r"\d\.\d\.\d", g)}
    return eqs, algs, thms


def test_citation_parser():
    eqs, algs, thms = cited("Eqs. 4.5-4.7 and Eq. (2.10); Equation 2.3, Algorithms 1 and 3; "
                            "Theorem 2.4.1; Section 2.6 is not an equation")
    assert eqs == {"4.5", "4.7", "2.10", "2.3"}
    assert algs == {"1", "3"}
    assert thms == {"2.4.1"}


def _notebook_markdown():
    return "\n".join(cell.source for p in NOTEBOOKS for cell in nbformat.read(p, as_version=4).cells
                     if cell.cell_type == "markdown")


@pytest.mark.parametrize("where", ["notebooks", "docs/equations.md"])
def test_every_equation_algorithm_and_theorem_is_cited(where):
    text = _notebook_markdown() if where == "notebooks" else EQUATIONS_MD.read_text()
    eqs, algs, thms = cited(text)
    missing = ([f"Eq. {e}" for e in EQUATIONS if e not in eqs]
               + [f"Algorithm {a}" for a in ALGORITHMS if a not in algs]
               + [f"Theorem {t}" for t in THEOREMS if t not in thms])
    assert not missing, f"{where} does not cite: {', '.join(missing)}"


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # Box2D's SWIG types, on import
def test_equation_map_names_exist():
    """Every ``dylam_np.module.name`` / ``envs.module.name`` in docs/equations.md resolves."""
    names = sorted(set(re.findall(r"`((?:dylam_np|envs)(?:\.\w+)+)`", EQUATIONS_MD.read_text())))
    assert names, "docs/equations.md names no functions"
    missing = []
    for name in names:
        parts = name.split(".")
        for cut in range(len(parts), 0, -1):  # the longest importable prefix, then attributes
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
            except ImportError:
                continue
            try:
                for attr in parts[cut:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                missing.append(name)
            break
        else:
            missing.append(name)
    assert not missing, f"docs/equations.md names what does not exist: {missing}"


def test_equation_map_sections_exist():
    """Each "notebook.ipynb § Heading" of docs/equations.md is a heading of that notebook (both
    read without a closing *(optional)* mark and the asterisks at their ends)."""
    refs = re.findall(r"(ch\d[a-z]?_\w+\.ipynb) § (.+?)\s*(?=\||<br>|$)", EQUATIONS_MD.read_text(),
                      flags=re.M)
    assert refs, "docs/equations.md points to no notebook section"
    headings = {}
    for p in NOTEBOOKS:
        nb = nbformat.read(p, as_version=4)
        headings[p.name] = [line.lstrip("#").strip().removesuffix("*(optional)*").strip()
                            .strip("*").strip() for cell in nb.cells
                            if cell.cell_type == "markdown"
                            for line in cell.source.splitlines() if line.startswith("#")]
    bad = [(nb, h) for nb, h in refs
           for heading in [h.strip().removesuffix("*(optional)*").strip().strip("*").strip()]
           if heading not in headings.get(nb, [])]
    assert not bad, f"docs/equations.md points to missing notebook sections: {bad}"


def test_chapter_5_draws_no_empty_figure(kernel_spec_manager):
    """Every figure ch5 draws, inline or saved (matplotlib renders each through
    ``FigureCanvasBase.print_figure``), passes ``dylam_np.runs.run_plots.check_drawn``: no axes
    without data and no curve of fewer than two finite points (issue 18: three empty
    figures once passed as agreement). Runs a copy with a first cell that checks each one."""
    path = NOTEBOOK_DIR / "ch5_experiments.ipynb"
    nb = nbformat.read(path, as_version=4)
    hook = nbformat.v4.new_code_cell(
        "from matplotlib.backend_bases import FigureCanvasBase as _Canvas\n"
        "from dylam_np.runs.run_plots import check_drawn as _check_drawn\n"
        "_checked, _print_figure = [], _Canvas.print_figure\n"
        "def _print_checked(self, *args, **kwargs):\n"
        "    _checked.append(_check_drawn(self.figure))\n"
        "    return _print_figure(self, *args, **kwargs)\n"
        "_Canvas.print_figure = _print_checked")
    count = nbformat.v4.new_code_cell("print('figures checked:', len(_checked))")
    nb.cells = [hook, *nb.cells, count]
    try:
        execute_script.run(nb, kernel_spec_manager, DEADLINE[path.name])
    except nbclient.exceptions.CellExecutionError as err:
        pytest.fail(f"{path.name}:\n{_cell_error_report(err)}", pytrace=False)
    shown = sum("image/png" in out.get("data", {}) for cell in nb.cells
                for out in cell.get("outputs", []))
    checked = int(re.search(r"figures checked: (\d+)", nb.cells[-1].outputs[0]["text"])[1])
    assert shown > 20 and checked >= shown, (shown, checked)


#: The longest a chapter of the thesis's straight line may be (issue 30): the project's own
#: studies live in the appendices, each pointed to from the chapter it extends.
MAX_CHAPTER_CELLS = 70


@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if re.match(r"ch[1-6]_", p.name)],
                         ids=lambda p: p.stem)
def test_a_chapter_is_short_and_points_to_its_appendices(path):
    nb = nbformat.read(path, as_version=4)
    assert len(nb.cells) <= MAX_CHAPTER_CELLS, (
        f"{path.name} has {len(nb.cells)} cells, more than {MAX_CHAPTER_CELLS}: move a study "
        "beyond the thesis into an appendix notebook, or merge one-step cells")
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    linked = set(re.findall(r"appendix_[a-z]_\w+\.ipynb", text))
    assert linked or "No appendix extends this chapter" in text or "appendix_a_..." in text, (
        f"{path.name} neither points to an appendix nor says that none extends it")
    for name in linked:
        assert (NOTEBOOK_DIR / name).is_file(), f"{path.name} points to a missing {name}"
