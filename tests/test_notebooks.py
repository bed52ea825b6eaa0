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
absolute paths of this machine in its outputs, and under 1.5 MB. The fresh run's outputs must
match the committed ones up to numbers: the same kinds of output per cell, the same text once
every number (and memory address) is masked, the same count of figures. Digits may move with
float noise or another machine's BLAS; words, lines and figures may not. The fix for any of
these failures is ``python notebooks/execute.py NAME`` and a commit of the result.

Equation map. ``docs/equations.md``: every numbered equation of Chapters 2 and 4 (2.1-2.14,
4.1-4.13), every algorithm (1-4) and every theorem must be cited both there and in the markdown
of at least one notebook; every ``dylam_np.`` / ``envs.`` name it lists must exist; every
notebook section it points to must exist.
"""
import importlib
import importlib.util
import re
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
EQUATIONS_MD = ROOT / "docs" / "equations.md"
IDS = [p.stem for p in NOTEBOOKS]


def _load_execute_script():
    """``notebooks/execute.py`` as a module: the one definition of how a notebook is run."""
    spec = importlib.util.spec_from_file_location("notebook_execute", NOTEBOOK_DIR / "execute.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


execute_script = _load_execute_script()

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
    one, as "Tables 2 and 3"), followed by a code cell that draws or prints it."""
    nb = nbformat.read(NOTEBOOK_DIR / "ch5_experiments.ipynb", as_version=4)
    found = set()
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown" or not cell.source.startswith("## "):
            continue
        title = cell.source.splitlines()[0]
        numbers = {("Fig.", int(n)) for n in re.findall(r"Figs?\. (\d+)", title)}
        numbers |= {("Table", int(n)) for n in re.findall(r"Tables? (\d+)(?: and \d+)?", title)}
        numbers |= {("Table", int(n)) for n in re.findall(r"Tables \d+ and (\d+)", title)}
        following = next((c for c in nb.cells[i + 1:] if c.cell_type == "code"), None)
        if numbers and following is not None and following.outputs:
            found |= numbers
    wanted = {("Fig.", n) for n in range(7, 20)} | {("Table", n) for n in (1, 2, 3)}
    assert not wanted - found, f"ch5 has no section for {sorted(wanted - found)}"


_NUMBER = re.compile(r"0x[0-9a-fA-F]+|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|\bnan\b|\binf\b")


def _mask(text):
    """Numbers -> "#", and spaces dropped (a sign flip of a ~0 entry re-aligns an array's columns)."""
    return re.sub(r"[ \t]+", "", _NUMBER.sub("#", text))


def outputs_up_to_numbers(nb):
    """Per code cell, its outputs up to numbers: consecutive stream outputs merged (the kernel may
    split one print across several), text through ``_mask``, figures by their MIME type only."""
    cells = []
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        outs = []
        for out in cell.get("outputs", []):
            kind = out["output_type"]
            if kind == "stream":
                text = _mask(out["text"])
                if outs and outs[-1][0] == ("stream", out["name"]):
                    outs[-1] = (outs[-1][0], outs[-1][1] + text)
                else:
                    outs.append((("stream", out["name"]), text))
            elif kind in ("display_data", "execute_result"):
                data = out.get("data", {})
                text = _mask(data.get("text/plain", ""))
                outs.append(((kind, tuple(sorted(m for m in data if m != "text/plain"))), text))
            else:
                outs.append(((kind,), ""))
        cells.append(outs)
    return cells


def test_outputs_up_to_numbers_ignores_digits_and_stream_splits_only():
    stream = lambda text: nbformat.v4.new_output("stream", name="stdout", text=text)  # noqa: E731
    one = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "x", outputs=[stream("loss 0.1234\n"), stream("err 1e-10 at <obj 0x7f3a9c>\n")])])
    two = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "x", outputs=[stream("loss -0.1301\nerr 9.8e-11 at <obj 0x55d1>\n")])])
    assert outputs_up_to_numbers(one) == outputs_up_to_numbers(two)
    three = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "x", outputs=[stream("loss 0.1234\nerror 1e-10\n")])])
    assert outputs_up_to_numbers(one) != outputs_up_to_numbers(three)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_fresh_outputs_match_the_committed_ones_up_to_numbers(path, kernel_spec_manager, fresh_runs):
    """Outputs are seeded and machine-independent: a re-run reproduces them, digits aside."""
    fresh = outputs_up_to_numbers(_fresh_run(path, kernel_spec_manager, fresh_runs))
    committed = outputs_up_to_numbers(nbformat.read(path, as_version=4))
    for i, (new, old) in enumerate(zip(fresh, committed)):
        assert new == old, (f"{path.name}, code cell {i}: the committed outputs differ from a fresh "
                            f"run beyond numbers (unseeded randomness, or the library changed "
                            f"since they were made?);\ncommitted: {old}\nfresh:     {new}\n"
                            + RERUN.format(stem=path.stem))
    assert len(fresh) == len(committed)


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
    """Each "notebook.ipynb § Heading" of docs/equations.md is a heading of that notebook."""
    refs = re.findall(r"(ch\d_\w+\.ipynb) § (.+?)\s*(?=\||<br>|$)", EQUATIONS_MD.read_text(),
                      flags=re.M)
    assert refs, "docs/equations.md points to no notebook section"
    headings = {}
    for p in NOTEBOOKS:
        nb = nbformat.read(p, as_version=4)
        headings[p.name] = [line.lstrip("#").strip() for cell in nb.cells
                            if cell.cell_type == "markdown"
                            for line in cell.source.splitlines() if line.startswith("#")]
    bad = [(nb, h) for nb, h in refs
           for heading in [h.strip().strip("*").strip()]
           if heading not in headings.get(nb, [])]
    assert not bad, f"docs/equations.md points to missing notebook sections: {bad}"


def test_chapter_5_draws_no_empty_figure(kernel_spec_manager):
    """Every figure ch5 draws, inline or saved (matplotlib renders each through
    ``FigureCanvasBase.print_figure``), passes ``dylam_np.plots.check_drawn``: no axes
    without data and no curve of fewer than two finite points (issue 18: three empty
    figures once passed as agreement). Runs a copy with a first cell that checks each one."""
    path = NOTEBOOK_DIR / "ch5_experiments.ipynb"
    nb = nbformat.read(path, as_version=4)
    hook = nbformat.v4.new_code_cell(
        "from matplotlib.backend_bases import FigureCanvasBase as _Canvas\n"
        "from dylam_np.plots import check_drawn as _check_drawn\n"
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
