"""``notebooks/execute.py`` loaded as a module, for the tests that run or break it: the one
definition of how a notebook is run is that script, and every test loads it the same way."""
import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "notebooks" / "execute.py"


def load(name="notebook_execute"):
    """A fresh copy of the script as a module called ``name`` (a test may patch its copy's
    names without touching another test's)."""
    spec = importlib.util.spec_from_file_location(name, SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
