"""The notebooks are tests: execute every ``notebooks/*.ipynb``, and check the equation map.

Each notebook walks through one chapter of the thesis and asserts the numeric identities it
shows (``assert np.allclose(...)``), so running it top to bottom is a test of the library.
They run in a fresh kernel started from *this* interpreter (``sys.executable``) through a
temporary kernelspec, so the result does not depend on which Python a ``python3``
kernelspec elsewhere on the machine points at; the working directory is the repository root.

The notebooks are committed without outputs (small repository, clean diffs); a test checks it.

The equation map ``docs/equations.md`` is checked too: every numbered equation of Chapters 2
and 4 (2.1-2.14, 4.1-4.13), every algorithm (1-4) and every theorem must be cited both there
and in the markdown of at least one notebook; every ``dylam_np.`` / ``envs.`` name it lists
must exist; every notebook section it points to must exist.
"""
import importlib
import json
import os
import re
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
from jupyter_client.kernelspec import KernelSpecManager  # noqa: E402  (after the skips)
from jupyter_client.manager import AsyncKernelManager  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIR = ROOT / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
EQUATIONS_MD = ROOT / "docs" / "equations.md"

#: Whole-notebook deadlines in seconds: a guard against hangs, far above the normal run time
#: (each notebook takes seconds to tens of seconds), not a speed test.
DEADLINE = {"ch5_experiments.ipynb": 300}
DEFAULT_DEADLINE = 240
KERNEL_NAME = "dylam-np-test-python"

#: Everything the thesis numbers in Chapters 2 and 4.
EQUATIONS = [f"2.{i}" for i in range(1, 15)] + [f"4.{i}" for i in range(1, 14)]
ALGORITHMS = ["1", "2", "3", "4"]
THEOREMS = ["2.4.1", "4.1.1", "4.2.1"]


# ------------------------------------------------------------------------------ execution

@pytest.fixture(scope="session")
def kernel_spec_manager(tmp_path_factory):
    """A kernelspec whose argv runs ipykernel under ``sys.executable``, in a temporary dir."""
    kernels = tmp_path_factory.mktemp("kernels")
    spec_dir = kernels / KERNEL_NAME
    spec_dir.mkdir()
    pythonpath = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    spec = {
        "argv": [sys.executable, "-Xfrozen_modules=off", "-m", "ipykernel_launcher",
                 "-f", "{connection_file}"],
        "display_name": f"dylam-np tests ({sys.executable})",
        "language": "python",
        "env": {"PYTHONPATH": pythonpath, "PYDEVD_DISABLE_FILE_VALIDATION": "1"},
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    return KernelSpecManager(kernel_dirs=[str(kernels)], ensure_native_kernel=False)


def _cell_error_report(err):
    """The failing cell's source and the traceback, without colour codes, short enough to read."""
    return re.sub(r"\x1b\[[0-9;]*m", "", str(err))[-6000:]


def execute(nb, kernel_spec_manager, deadline_s):
    """Run ``nb`` in place in a fresh kernel of ``KERNEL_NAME`` with cwd = the repository root.

    ``deadline_s`` bounds the whole notebook: each cell may use what the earlier ones left.
    """
    start = time.perf_counter()

    def remaining(cell):
        # nbclient treats a timeout <= 0 as "no timeout"; keep at least one second
        return max(1.0, deadline_s - (time.perf_counter() - start))

    km = AsyncKernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=kernel_spec_manager)
    client = nbclient.NotebookClient(
        nb, km=km, timeout_func=remaining, startup_timeout=120, allow_errors=False,
        resources={"metadata": {"path": str(ROOT)}})
    client.execute(cwd=str(ROOT))
    return time.perf_counter() - start


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, kernel_spec_manager, record_property):
    nb = nbformat.read(path, as_version=4)
    deadline_s = DEADLINE.get(path.name, DEFAULT_DEADLINE)
    try:
        elapsed = execute(nb, kernel_spec_manager, deadline_s)
    except nbclient.exceptions.CellTimeoutError as err:
        pytest.fail(f"{path.name} passed its {deadline_s} s deadline:\n{err}", pytrace=False)
    except nbclient.exceptions.CellExecutionError as err:
        pytest.fail(f"{path.name} failed:\n{_cell_error_report(err)}", pytrace=False)
    record_property("execution_seconds", round(elapsed, 2))
    print(f"{path.name}: executed in {elapsed:.1f} s")


def test_kernel_runs_this_interpreter_in_the_repository_root(kernel_spec_manager):
    """The notebooks' kernel is ``sys.executable`` (not whatever "python3" points at), its
    working directory is the repository root, and a failing cell fails the run."""
    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("import os, sys\nprint(sys.executable)\nprint(os.getcwd())"),
    ])
    execute(nb, kernel_spec_manager, 60)
    lines = nb.cells[0].outputs[0]["text"].splitlines()
    assert os.path.realpath(lines[0]) == os.path.realpath(sys.executable)
    assert os.path.realpath(lines[1]) == os.path.realpath(ROOT)
    failing = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("assert 1 == 2, 'boom'")])
    with pytest.raises(nbclient.exceptions.CellExecutionError, match="boom"):
        execute(failing, kernel_spec_manager, 60)


def test_there_is_a_notebook_per_chapter():
    names = [p.name for p in NOTEBOOKS]
    for chapter in range(1, 7):
        assert any(n.startswith(f"ch{chapter}_") for n in names), (chapter, names)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.get("outputs", []) == [] and cell.get("execution_count") is None, (
                f"{path.name} cell {i} holds outputs; clear them before committing "
                "(jupyter nbconvert --clear-output --inplace notebooks/*.ipynb)")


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
