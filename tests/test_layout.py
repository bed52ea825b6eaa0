"""The package's architecture, read from its source: layers that import only downward, no
import cycle, no private name used across modules, no module over 400 lines.

The layers, bottom to top (``LAYERS``): ``core`` (networks, optimiser, PPO, DDPG),
``theory`` (exact tabular MDPs) and ``weighting`` (static and dynamic lambda), ``runs`` (a run's
configuration, directory and loops), ``experiments`` (sweeps, summaries, statistics), ``figures``
and ``course``, and on top the thin entry modules of the command lines (``python -m
dylam_np.train``, ...). A module may import its own layer and the ones below; an import that
goes up, or two modules that import each other however indirectly, mean a layer is missing or a
module does two jobs. Every import counts, a function's own included.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "dylam_np"
#: Each folder's layer; a module at the package's top is an entry module (the highest).
LAYERS = {"core": 0, "theory": 1, "weighting": 1, "runs": 2, "experiments": 3, "figures": 4,
          "course": 5}
ENTRY = 6
MAX_LINES = 400


def module_name(path):
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer(name):
    parts = name.split(".")
    if len(parts) == 1:
        return -1  # dylam_np itself: its __init__ imports nothing
    return LAYERS.get(parts[1], ENTRY)


def modules():
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports(name, path):
    """``[(line, imported module, [names])]`` of every import in the module, resolved to
    absolute dylam_np names (``from . import x`` gives the submodule ``x`` where it is one)."""
    known = modules()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name, []) for a in node.names if a.name.startswith("dylam_np")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.startswith("dylam_np"):
                target = node.module
            else:
                continue
            names = [a.name for a in node.names]
            subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in known]
            if subs and len(subs) == len(names):
                found += [(node.lineno, s, []) for s in subs]
            else:
                found.append((node.lineno, target, names))
    return found


def graph():
    known = modules()
    edges = {}
    for name, path in known.items():
        edges[name] = {t for _, t, _ in imports(name, path) if t in known and t != name}
    return edges


def test_every_import_of_the_package_names_a_module_that_exists():
    known = modules()
    missing = [f"{path.relative_to(ROOT)}:{line} imports {target}, which does not exist"
               for name, path in known.items() for line, target, _ in imports(name, path)
               if target not in known]
    assert not missing, "\n".join(missing)


def test_imports_go_only_down_the_layers():
    up = []
    for name, path in modules().items():
        for line, target, _ in imports(name, path):
            if layer(target) > layer(name):
                up.append(f"{path.relative_to(ROOT)}:{line} imports {target} (layer "
                          f"{layer(target)}) from layer {layer(name)}")
    assert not up, "imports that go up a layer:\n" + "\n".join(up)


def test_there_is_no_import_cycle():
    selves = [f"{name} imports itself" for name, path in modules().items()
              for _, target, _ in imports(name, path) if target == name]
    assert not selves, "\n".join(selves)
    edges = graph()
    cycles, state = [], {}

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(edges[node]):
            if state.get(nxt) == "open":
                cycles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_no_private_name_is_used_across_modules():
    found = []
    known = modules()
    for name, path in known.items():
        tree = ast.parse(path.read_text())
        aliases = {}  # local name -> dylam_np module it refers to
        for line, target, names in imports(name, path):
            found += [f"{path.relative_to(ROOT)}:{line} imports {n} from {target}"
                      for n in names if n.startswith("_") and not n.startswith("__")]
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for a in node.names:
                    aliases[a.asname or a.name.split(".")[0]] = a.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.attr.startswith("_") and not node.attr.startswith("__")
                    and node.value.id in aliases):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} uses "
                             f"{node.value.id}.{node.attr}")
    assert not found, "private names used across modules:\n" + "\n".join(found)


def test_no_module_is_over_400_lines():
    long = [f"{p.relative_to(ROOT)}: {n} lines" for p in sorted(PACKAGE.rglob("*.py"))
            if (n := len(p.read_text().splitlines())) > MAX_LINES]
    assert not long, f"modules over {MAX_LINES} lines (split them along a seam):\n" + "\n".join(long)


@pytest.mark.parametrize("source, bad", [
    ("from .runs.train import main\n", False),
    ("from ..figures import curves\n", True),
])
def test_the_layer_check_sees_an_upward_import(tmp_path, source, bad):
    """The check itself: a runs/ module importing figures/ is an upward import."""
    name = "dylam_np.runs.probe" if bad else "dylam_np.train_probe"
    path = tmp_path / "probe.py"
    path.write_text(source)
    ups = [t for _, t, _ in imports(name, path) if layer(t) > layer(name)]
    assert bool(ups) == bad
