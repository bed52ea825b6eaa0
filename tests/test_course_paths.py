"""Every file and module a notebook's prose names in backticks exists (review of issue 30).

A student who reads "the checkers are in `dylam_np.course.exercises`" or "the solution is in
`dylam_np/course/solutions/ch2.py`" goes looking for it; a stale name sends them nowhere. For
every markdown cell of every notebook, this test takes each backticked span and checks

* each repository path in it (one that starts with a top-level folder of the repository, such
  as ``dylam_np/``, ``docs/``, ``tests/``, ``envs/``), a run-directory range such as
  ``docs/data/soccer/DyLam__1..3`` standing for its first and last directory and a pattern such
  as ``DyLam__*`` for at least one match, and each notebook
  named by file name: the file or folder exists;
* each dotted name that starts with ``dylam_np.``: its longest importable prefix is a module, at
  least ``dylam_np.x``, and the rest are attributes of it (``dylam_np.core.ppo.PPO.iterate``).
  Call arguments and subscripts after the name (``PRESETS["soccer"]``, ``PPOConfig()``) are
  dropped.

Bare file names (``facts.json``, ``metrics.csv``) name files inside a run directory, not a
repository path, and are not checked.
"""
import importlib
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
TOP_DIRS = sorted(p.name for p in ROOT.iterdir() if p.is_dir() and not p.name.startswith("."))

BACKTICKS = re.compile(r"`([^`\n]+)`")
PATH = re.compile(r"(?<![\w./])((?:%s)/[\w./*-]*)" % "|".join(map(re.escape, TOP_DIRS)))
NOTEBOOK_NAME = re.compile(r"(?<![\w./])([\w-]+\.ipynb)\b")
MODULE = re.compile(r"(?<![\w.])(dylam_np(?:\.\w+)+)")
RUN_RANGE = re.compile(r"^(.*__)(\d+)\.\.(\d+)$")


def quoted_names(text):
    """The repository paths, notebook names and ``dylam_np.`` names in ``text``'s backticks."""
    paths, modules = [], []
    for span in BACKTICKS.findall(text):
        paths += [m.rstrip(".") for m in PATH.findall(span)]
        paths += ["notebooks/" + m for m in NOTEBOOK_NAME.findall(span) if "/" not in m]
        modules += MODULE.findall(span)
    return paths, modules


def path_exists(path):
    """Whether ``path`` (relative to the repository) exists; a ``__1..3`` range needs both ends."""
    if "*" in path:
        return any(ROOT.glob(path))
    m = RUN_RANGE.match(path.rstrip("/"))
    if m:
        return all((ROOT / (m.group(1) + k)).exists() for k in (m.group(2), m.group(3)))
    return (ROOT / path).exists()


def name_resolves(dotted):
    """Whether ``dotted`` is a module of ``dylam_np`` (at least ``dylam_np.x``) plus attributes."""
    parts = dotted.split(".")
    for k in range(len(parts), 1, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ModuleNotFoundError as e:
            if e.name is None or not ".".join(parts[:k]).startswith(e.name):
                raise
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_the_scanner_catches_the_stale_names():
    """The names the review found stale fail, their corrections pass."""
    stale_paths, stale_modules = quoted_names(
        "from `dylam_np.exercises` (`dylam_np/course/exercises/solutions.py`)")
    assert not path_exists(stale_paths[0]) and not name_resolves(stale_modules[0])
    good_paths, good_modules = quoted_names(
        "from `dylam_np.course.exercises` (`dylam_np/course/solutions/ch2.py`), "
        "`docs/data/soccer/DyLam__1..3`, `dylam_np.runs.presets.PRESETS[\"soccer\"]`, "
        "`ch2_background.ipynb`, `docs/data/soccer_grid/DyLam__*`")
    assert sorted(good_paths) == sorted([
        "dylam_np/course/solutions/ch2.py", "docs/data/soccer/DyLam__1..3",
        "docs/data/soccer_grid/DyLam__*", "notebooks/ch2_background.ipynb"])
    assert all(map(path_exists, good_paths)) and all(map(name_resolves, good_modules))
    assert not path_exists("docs/data/soccer/DyLam__1..9")
    assert not name_resolves("dylam_np.core.ppo.NoSuchThing")


@pytest.mark.parametrize("nb_path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_quoted_path_and_module_exists(nb_path):
    nb = json.loads(nb_path.read_text(encoding="utf-8"))
    missing = []
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] != "markdown":
            continue
        paths, modules = quoted_names("".join(cell["source"]))
        missing += [f"cell {i}: path `{p}`" for p in paths if not path_exists(p)]
        missing += [f"cell {i}: name `{m}`" for m in modules if not name_resolves(m)]
    assert not missing, f"{nb_path.name} quotes names that do not exist:\n" + "\n".join(missing)
