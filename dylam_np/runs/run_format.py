"""What a valid file of a run directory is: the checks behind ``run_dir``'s readers.

``run_dir`` owns the format and is the module to import; this one parses and checks, and
raises ``DamagedRunFile`` (one line: the file and what is wrong) for a file that is there
but is not what ``run_dir`` writes.
"""
import csv
import io
import json
import math
import os
import zipfile
import zlib

import numpy as np

CONFIG = "config.json"


class NotARunDirectory(ValueError):
    """A path that lacks a file every run directory has."""


class DamagedRunFile(NotARunDirectory):
    """A file of a run directory that is there but is not what this module writes: a
    truncated, empty or foreign ``.npz``, a ``config.json`` that is not JSON or holds a bad
    setting, a CSV with another header or a malformed row. ``str(e)`` is one line,
    ``"<path>: <what is wrong>"``, and ``e.path`` is the file."""

    def __init__(self, path, what):
        self.path = os.fspath(path)
        super().__init__(f"{self.path}: {' '.join(str(what).split())}")


def short(value, width=40):
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def read_bytes(path, size=-1):
    try:
        with open(path, "rb") as f:
            return f.read(size)
    except OSError as e:
        raise DamagedRunFile(path, f"cannot be read ({e.strerror or e})")


def read_text(path, complete_lines=False):
    """The text of ``path``; with ``complete_lines``, up to its last newline (a last line
    without one is a row being written, or torn by a kill, and is left out)."""
    data = read_bytes(path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise DamagedRunFile(path, f"is not text (byte {e.start} is not UTF-8)")
    return text[:text.rfind("\n") + 1] if complete_lines else text


def _check_header(path, header, columns, required):
    if header[0] != "step":
        raise DamagedRunFile(path, f"its header starts with {short(header[0])}, expected 'step'")
    seen = set()
    for name in header:
        if not name or name in seen:
            raise DamagedRunFile(path, f"its header has {'a repeated' if name else 'an empty'} "
                                       f"column name {name!r}")
        seen.add(name)
    if columns is not None and header != list(columns):
        k = next((k for k, (a, b) in enumerate(zip(header, columns)) if a != b),
                 min(len(header), len(columns)))
        got = repr(header[k]) if k < len(header) else "missing"
        want = f"{columns[k]!r}" if k < len(columns) else "no column"
        raise DamagedRunFile(path, f"its header's column {k + 1} is {got}, the run's {CONFIG} "
                                   f"gives {want}")
    missing = [c for c in required if c not in seen]
    if missing:
        raise DamagedRunFile(path, f"has no column {', '.join(missing)} (its header has "
                                   f"{len(header)}: {short(','.join(header), 60)})")


def load_csv(path, columns=None, required=()):
    """A CSV written by ``RunWriter`` (or ``run_summary``) as a dict of float columns, empty
    cells NaN; ``DamagedRunFile`` unless its header starts with ``step`` (and is ``columns``
    if given, and holds ``required``), every row is as long as the header, every cell is a
    number or empty, and the steps are there and never decrease. A last line without its
    newline is left out (see the module docstring)."""
    reader = csv.reader(io.StringIO(read_text(path, complete_lines=True), newline=""))
    rows, last = [], -math.inf
    try:
        header = next(reader, None)
        if not header:
            raise DamagedRunFile(path, "is empty or its first line is, expected a header "
                                       "starting with 'step'")
        _check_header(path, header, columns, required)
        for row in reader:
            line = reader.line_num
            if len(row) != len(header):
                raise DamagedRunFile(path, f"line {line} has {len(row)} cells, its header has "
                                           f"{len(header)}")
            try:
                values = [float(cell) if cell != "" else math.nan for cell in row]
            except ValueError:
                j = next(j for j, cell in enumerate(row) if not _is_float(cell))
                raise DamagedRunFile(path, f"line {line}, column {header[j]}: "
                                           f"{short(row[j], 24)} is not a number")
            if not math.isfinite(values[0]) or values[0] < last:
                raise DamagedRunFile(path, f"line {line}: step {short(row[0], 24)} " + (
                    f"is below the step of the line before, {last:.15g} (steps never decrease)"
                    if math.isfinite(values[0]) else "is not a number"))
            last = values[0]
            rows.append(values)
    except csv.Error as e:
        raise DamagedRunFile(path, f"is not CSV (line {reader.line_num}: {e})")
    table = np.array(rows, dtype=np.float64).reshape(len(rows), len(header)).T.copy()
    return dict(zip(header, table))


def _is_float(text):
    try:
        float(text)
    except ValueError:
        return text == ""
    return True


def _int(v, low=None):
    return (isinstance(v, int) and not isinstance(v, bool)) and (low is None or v >= low)


def _num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _names(v):
    return isinstance(v, list) and bool(v) and all(isinstance(x, str) and x for x in v)


def _nums(v, n):
    return isinstance(v, list) and len(v) == n > 0 and all(_num(x) for x in v)


def _count(c, names, v):
    """How many numbers ``v`` must hold: one per entry of the list ``c[names]`` (any number,
    if the config does not say)."""
    if _names(c.get(names)):
        return len(c[names])
    return len(v) if isinstance(v, list) else -1


def _ranges(v, c):
    if v is None or v == "auto":
        return True
    return (isinstance(v, list) and len(v) == 2 and isinstance(v[0], list)
            and all(_nums(r, _count(c, "reward_names", v[0])) for r in v)
            and all(lo < hi for lo, hi in zip(*v)))


def _methods():
    from ..weighting import METHODS
    return METHODS


#: Each setting of ``config.json``: (is the value valid, given the config; what is valid).
CONFIG_FIELDS = {
    "env": (lambda v, c: isinstance(v, str) and bool(v), "a gymnasium id"),
    "algo": (lambda v, c: v in ("ppo", "ddpg"), "'ppo' or 'ddpg'"),
    "weighting": (lambda v, c: v in _methods(), "one of " + ", ".join(
        repr(k) for k in sorted(_methods()))),
    "params": (lambda v, c: isinstance(v, dict) and all(
        isinstance(k, str) and _num(x) for k, x in v.items()), "an object of numbers"),
    "reward_names": (lambda v, c: _names(v), "a non-empty list of names"),
    "train_reward_names": (lambda v, c: _names(v), "a non-empty list of names"),
    "ranges": (_ranges, "null, 'auto' or [R_min, R_max], a number per reward component each, "
                        "R_min < R_max"),
    "weights": (lambda v, c: v is None or _nums(v, _count(c, "train_reward_names", v)),
                "null or a number per trained component"),
    "tau": (lambda v, c: _num(v) and 0 <= v < 1, "a number in [0, 1)"),
    "queue_len": (lambda v, c: _int(v, 1), "an integer >= 1"),
    "floor": (lambda v, c: _num(v) and v >= 0, "a number >= 0"),
    "total_steps": (lambda v, c: _int(v, 1), "an integer >= 1"),
    "seed": (lambda v, c: _int(v, 0), "an integer >= 0 (NumPy's seeds are)"),
    "checkpoint_every": (lambda v, c: _int(v, 1), "an integer >= 1"),
    "success_key": (lambda v, c: v is None or isinstance(v, str) and bool(v), "null or a name"),
    "out": (lambda v, c: isinstance(v, str) and bool(v), "the run directory's path"),
    "algo_config": (lambda v, c: isinstance(v, dict), "an object of hyperparameters"),
}
#: The settings every run's ``config.json`` has (``train`` writes more: ``floor``,
#: ``success_key``, ``out``; a summary has no ``out``).
RUN_KEYS = ("env", "algo", "weighting", "reward_names", "train_reward_names", "ranges",
            "weights", "tau", "queue_len", "total_steps", "seed", "checkpoint_every",
            "algo_config")


def check_config(config, path=CONFIG, required=()):
    """``DamagedRunFile`` unless every setting of ``config`` that ``CONFIG_FIELDS`` knows is
    valid and the ``required`` ones are there."""
    missing = [k for k in required if k not in config]
    if missing:
        raise DamagedRunFile(path, f"has no setting {', '.join(map(repr, missing))} (a run's "
                                   f"{CONFIG} has every setting of the run)")
    for key, (valid, what) in CONFIG_FIELDS.items():
        if key in config and not valid(config[key], config):
            raise DamagedRunFile(path, f"setting {key!r} is {short(config[key])}, expected "
                                       f"{what}")
    options = _methods()[config["weighting"]].options if "weighting" in config else ()
    for needs in ("weights", "ranges"):
        if needs in options and needs in config and config[needs] is None:
            raise DamagedRunFile(path, f"setting {needs!r} is null, but weighting "
                                       f"{config['weighting']!r} needs it")


NPZ_ERRORS = (OSError, ValueError, EOFError, KeyError, IndexError, TypeError,
              zipfile.BadZipFile, zlib.error)
#: What each file of ``core.nn.save_state`` holds at its top level, and of what kind.
NEEDS = {"checkpoint.npz": {"actor": "dict", "global_step": "int"},
         "best.npz": {"actor": "dict", "step": "int", "mean_return": "number"}}


def kind_ok(value, kind):
    if kind == "dict":
        return isinstance(value, dict)
    value = value if isinstance(value, np.ndarray) else np.asarray(value)
    if value.shape != () or value.dtype.kind not in ("iu" if kind == "int" else "iuf"):
        return False
    return kind == "int" and value >= 0 or kind == "number" and bool(np.isfinite(value))


def parse_config(path, required=()):
    """The JSON object of ``path`` (a ``config.json``), checked by ``check_config``."""
    text = read_text(path)
    if not text.strip():
        raise DamagedRunFile(path, "is empty, expected a JSON object of the run's settings")
    try:
        config = json.loads(text)
    except json.JSONDecodeError as e:
        raise DamagedRunFile(path, f"is not JSON ({e.msg} at line {e.lineno} column {e.colno})")
    if not isinstance(config, dict):
        raise DamagedRunFile(path, f"holds a JSON {type(config).__name__}, expected an object "
                                   "of the run's settings")
    check_config(config, path, required)
    return config


def _top_level_keys(path):
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
    except (OSError, zipfile.BadZipFile):
        return []
    return sorted({n.removeprefix("json:").removesuffix(".npy").split("/")[0] for n in names})


def check_state_file(path, state, needs):
    """``DamagedRunFile`` unless ``state`` (read from ``path``) holds ``needs`` (key: kind,
    as in ``NEEDS``)."""
    for key, kind in needs.items():
        if key not in state:
            held = ", ".join(_top_level_keys(path)) or "nothing"
            raise DamagedRunFile(path, f"holds no {key!r} (it holds {short(held, 60)}): not a "
                                       f"{os.path.basename(path)} of this project")
        if not kind_ok(state[key], kind):
            raise DamagedRunFile(path, f"its {key!r} is {short(state[key])}, expected "
                                       + {"dict": "a dict of arrays", "int": "an integer >= 0",
                                          "number": "a finite number"}[kind])
