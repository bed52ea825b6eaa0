"""The run directory, the one owner of its format: results are files, not screens.

A run directory holds::

    config.json         every setting of the run (enough to resume it)
    metrics.csv         one row per finished episode: step, original return, each component's
                        return, length, and the success flag (``landed`` or ``goal``)
    weights.csv         step and each lambda_i, once per weight update
    ranges.csv          step and each R_min_i, R_max_i whenever ``--ranges auto`` revises them
    losses.csv          step and each loss, once per iteration
    checkpoint.npz      networks, optimiser, weighting and RNG state (``nn.save_state``)
    best.npz            the policy (actor) when the 100-episode mean return was at its best,
                        with that mean and its step
    invocations.jsonl   one line per process the sweep runner started on it (``sweep.py``)
    train.log           that process's output (``sweep.py``)
    .lock               while a process writes the directory: its lock (``locking.py``)
    *.png               figures drawn from the CSVs at the end (``plots.plot_run``)

Rows are appended and flushed as the run goes; ``RunWriter(..., resume_step=S)`` drops any
row written after the checkpoint at step ``S`` (a run killed between two checkpoints) and a
torn last line, so a resumed run's files read as if it had never stopped; ``history``
rebuilds the 100-episode window and best mean it continues with. Checkpoints and
``config.json`` are written atomically (a temporary file renamed into place). Every other module reads and writes
these files through the functions here.
"""
import csv
import io
import json
import os

import numpy as np

from .nn import load_state, read_state_entry, save_state

CONFIG, CHECKPOINT, BEST = "config.json", "checkpoint.npz", "best.npz"
METRICS, WEIGHTS, LOSSES, RANGES = "metrics.csv", "weights.csv", "losses.csv", "ranges.csv"
INVOCATIONS = "invocations.jsonl"


class NotARunDirectory(ValueError):
    """A path that lacks a file every run directory has."""


# --------------------------------------------------------------------------- writing

def _fmt(x):
    if isinstance(x, (float, np.floating)):
        return "" if np.isnan(x) else repr(float(x))
    return str(x)


def config_text(config):
    """The text of ``config.json``."""
    return json.dumps(config, indent=2, sort_keys=True)


class DamagedRunFile(ValueError):
    """A run directory's file that cannot be what this module wrote: one line naming it."""


def _atomic_write(path, data):
    """Write ``data`` (bytes) to ``path`` through a temporary file renamed into place: a
    crash or a full disk leaves the old file or the new one, never half of one."""
    tmp = os.path.join(os.path.dirname(path) or ".", f".{os.path.basename(path)}.writing")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _resume_rows(path, header, resume_step):
    """The rows of ``path`` a run resumed at ``resume_step`` keeps, and whether its last
    line was torn (written without its newline: a kill during a write).

    ``DamagedRunFile`` if the file is missing, has other columns, or holds a row that is not
    ``len(header)`` numbers (empty cells allowed: NaN), anywhere but a torn last line.
    """
    name = os.path.basename(path)
    if not os.path.isfile(path):
        raise DamagedRunFile(f"{path} is missing: a resumed run needs every file it wrote "
                             "(restore it, or start the run again in a new directory)")
    with open(path, "rb") as f:
        data = f.read()
    torn = bool(data) and not data.endswith(b"\n")
    if torn:
        data = data[:data.rfind(b"\n") + 1]
    try:
        rows = list(csv.reader(data.decode().splitlines()))
    except (UnicodeDecodeError, csv.Error) as e:
        raise DamagedRunFile(f"{path} is not a CSV this project wrote: {e}") from None
    if not rows or rows[0] != list(header):
        got = rows[0] if rows else "nothing"
        raise DamagedRunFile(f"{path} has columns {got}, expected {list(header)}")
    keep = []
    for line, row in enumerate(rows[1:], start=2):
        try:
            if len(row) != len(header):
                raise ValueError(f"{len(row)} cells, expected {len(header)}")
            for cell in row:
                if cell != "":
                    float(cell)
            step = int(float(row[0]))
        except ValueError as e:
            raise DamagedRunFile(f"{path} line {line} is not a row of {name}: {e}") from None
        if step <= resume_step:
            keep.append(row)
    return keep, torn


def _trim_torn(path):
    """Cut ``path`` back to its last complete line (after a write that failed halfway)."""
    try:
        with open(path, "rb+") as f:
            size = f.seek(0, os.SEEK_END)
            if size == 0:
                return
            f.seek(max(0, size - 65536))
            tail = f.read()
            if not tail.endswith(b"\n"):
                f.truncate(size - len(tail) + tail.rfind(b"\n") + 1)
    except OSError:
        pass


class _Csv:
    def __init__(self, path, header, rows=None):
        """A new CSV with ``header``; ``rows`` (a resumed run's kept rows) written first."""
        self.path, self.header = path, list(header)
        text = io.StringIO()
        w = csv.writer(text)
        w.writerow(self.header)
        w.writerows(rows or [])
        _atomic_write(path, text.getvalue().encode())
        self.file = open(path, "a", newline="")
        self.writer = csv.writer(self.file)

    def write(self, row):
        self.writer.writerow([_fmt(x) for x in row])

    def flush(self):
        self.file.flush()

    def close(self):
        """Close, whatever happens; a row left half-written by a failed write is cut off."""
        try:
            self.file.close()
        except OSError:
            pass
        _trim_torn(self.path)


class RunWriter:
    """Writes a run directory as training goes (see the module docstring).

    ``reward_names`` name the logged components (``return_<name>`` columns),
    ``weight_names`` the weights (``lambda_<name>``; default the same), ``loss_names`` the
    columns of ``losses.csv``; ``success_key`` adds the success column; ``log_ranges``
    adds ``ranges.csv`` (``rmin_<name>``, ``rmax_<name>``).

    ``resume_step=S`` continues a run from its checkpoint at step ``S``: every CSV is read
    and checked before any file is written (``DamagedRunFile`` for a missing CSV, another
    header or a malformed row; nothing is then changed), rows after ``S`` are dropped, a
    torn last line is dropped with a notice (``notices``), and ``config.json`` is rewritten
    last, once the files are in order.
    """

    def __init__(self, out_dir, config, reward_names, loss_names, success_key=None,
                 resume_step=None, weight_names=None, log_ranges=False):
        self.dir = out_dir
        os.makedirs(out_dir, exist_ok=True)
        self.success_key = success_key
        self.loss_names = list(loss_names)
        names = weight_names or reward_names
        success_cols = [success_key] if success_key else []
        headers = {
            METRICS: ["step", "original_return"] + [f"return_{n}" for n in reward_names]
            + ["length"] + success_cols,
            WEIGHTS: ["step"] + [f"lambda_{n}" for n in names],
            LOSSES: ["step"] + self.loss_names,
        }
        if log_ranges:
            headers[RANGES] = (["step"] + [f"rmin_{n}" for n in names]
                               + [f"rmax_{n}" for n in names])
        kept, self.notices = {}, []
        if resume_step is not None:  # read and check everything before writing anything
            for name, header in headers.items():
                kept[name], torn = _resume_rows(os.path.join(out_dir, name), header,
                                                resume_step)
                if torn:
                    self.notices.append(f"{name}'s last line was cut off (the run was killed "
                                        "while writing it); dropped")
        files = {name: _Csv(os.path.join(out_dir, name), header, kept.get(name))
                 for name, header in headers.items()}
        # written on resume too (a resumed run may have a new --total-steps), once the CSVs
        # are in order
        _atomic_write(os.path.join(out_dir, CONFIG), config_text(config).encode())
        self.metrics, self.weights, self.losses = files[METRICS], files[WEIGHTS], files[LOSSES]
        self.ranges = files.get(RANGES)
        self._files = list(files.values())

    def kept_rows(self, name):
        """The rows of CSV ``name`` as they stand (a resumed run's history), as a column
        dict (``load_csv``)."""
        self.flush()
        return load_csv(os.path.join(self.dir, name))

    def log_episode(self, ep):
        row = [ep["step"], ep["original_return"], *ep["returns"], ep["length"]]
        if self.success_key:
            row.append(ep["success"])
        self.metrics.write(row)

    def log_weights(self, step, weights):
        self.weights.write([step, *weights])

    def log_ranges(self, step, r_min, r_max):
        self.ranges.write([step, *r_min, *r_max])

    def log_losses(self, step, losses):
        self.losses.write([step] + [losses.get(k, np.nan) for k in self.loss_names])

    def save_checkpoint(self, state):
        save_checkpoint(self.dir, state)

    def save_best(self, actor_state, mean_return, step):
        """Keep the policy of the best 100-episode mean so far (``best.npz``)."""
        save_state(os.path.join(self.dir, BEST), {"actor": actor_state, "step": int(step),
                                                  "mean_return": float(mean_return)})

    def flush(self):
        for f in self._files:
            f.flush()

    def close(self):
        for f in self._files:
            f.close()


# --------------------------------------------------------------------------- reading

def load_csv(path):
    """A CSV written by ``RunWriter`` as a dict of float columns (empty cells are NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = {h: np.full(len(body), np.nan) for h in header}
    for j, row in enumerate(body):
        for h, cell in zip(header, row):
            if cell != "":
                cols[h][j] = float(cell)
    return cols


def read_table(run_dir, name):
    """``metrics.csv``, ``weights.csv`` or ``losses.csv`` of a run; None if it has none."""
    path = os.path.join(run_dir, name)
    return load_csv(path) if os.path.isfile(path) else None


def read_config(run_dir):
    """The ``config.json`` of a run directory; ``NotARunDirectory`` if there is none."""
    path = os.path.join(run_dir, CONFIG)
    if not os.path.isfile(path):
        raise NotARunDirectory(f"{run_dir!r} has no {CONFIG} (is it a run directory?)")
    with open(path) as f:
        return json.load(f)


# --------------------------------------------------------------------------- checkpoints

def checkpoint_path(run_dir):
    return os.path.join(run_dir, CHECKPOINT)


def has_checkpoint(run_dir):
    return os.path.isfile(checkpoint_path(run_dir))


def save_checkpoint(run_dir, state):
    """Write an agent's ``state_dict`` atomically (a crash never leaves half a file)."""
    save_state(checkpoint_path(run_dir), state)


def load_checkpoint(run_dir, which="final"):
    """The final checkpoint (``checkpoint.npz``) or, ``which="best"``, ``best.npz``."""
    name = {"final": CHECKPOINT, "best": BEST}[which]
    path = os.path.join(run_dir, name)
    if not os.path.isfile(path):
        why = ("(the run has not yet had 100 episodes)" if which == "best"
               else "(is it a run directory?)")
        raise NotARunDirectory(f"{run_dir!r} has no {name} {why}")
    return load_state(path)


def best_so_far(run_dir):
    """``(mean_return, step)`` of a run's ``best.npz``, or None if it has none."""
    path = os.path.join(run_dir, BEST)
    if not os.path.isfile(path):
        return None
    return float(read_state_entry(path, "mean_return")), int(read_state_entry(path, "step"))


def checkpoint_step(run_dir):
    """The ``global_step`` of a run's checkpoint, read without loading the rest."""
    return int(read_state_entry(checkpoint_path(run_dir), "global_step"))


RUN_FILES = (CONFIG, METRICS, WEIGHTS, LOSSES, RANGES, CHECKPOINT, BEST)


def run_files(path):
    """The files of a run (config, CSVs, checkpoints) that ``path`` holds: a new run may
    only be written where this is empty."""
    return [n for n in RUN_FILES if os.path.isfile(os.path.join(path, n))]


def history(run_dir, resume_step=None):
    """What a run's progress line and ``best.npz`` depend on, rebuilt from its files: the
    last 100 episodes (as ``RunWriter.log_episode`` received them) and the best 100-episode
    mean with its step, as the training loop tracked them (after every iteration, one row
    of ``losses.csv`` each), up to ``resume_step``."""
    metrics, losses = read_table(run_dir, METRICS), read_table(run_dir, LOSSES)
    if resume_step is not None:
        metrics = {k: v[metrics["step"] <= resume_step] for k, v in metrics.items()}
    steps = metrics["step"]
    comps = np.stack([metrics[c] for c in metrics if c.startswith("return_")], axis=1)
    key = next((c for c in list(metrics)[-1:] if c in ("landed", "goal")), None)
    episodes = [{"step": int(steps[j]), "original_return": float(metrics["original_return"][j]),
                 "returns": comps[j], "length": int(metrics["length"][j]),
                 **({"success": float(metrics[key][j])} if key else {})}
                for j in range(len(steps))]
    if len(steps) and np.isnan(metrics["original_return"][0]):
        per_episode = np.array([comps[j].sum() for j in range(len(steps))])
    else:
        per_episode = metrics["original_return"]
    best = None
    ends = losses["step"] if resume_step is None else losses["step"][losses["step"] <= resume_step]
    for end in ends:
        n = int(np.searchsorted(steps, end, side="right"))
        if n >= 100:
            mean = float(np.mean(list(per_episode[n - 100:n])))
            if best is None or mean > best[0]:
                best = (mean, int(end))
    return episodes[-100:], best


def run_state(run_dir):
    """``(state, global_step, total_steps)`` of a run directory, state one of:

    ``fresh`` (neither config nor checkpoint), ``broken`` (a config but no checkpoint:
    killed before its first one), ``interrupted`` (a checkpoint short of ``total_steps``
    of its config) or ``finished``.
    """
    has_config = os.path.isfile(os.path.join(run_dir, CONFIG))
    if not has_checkpoint(run_dir):
        return ("broken" if has_config else "fresh"), None, None
    if not has_config:
        raise ValueError(f"{run_dir} has a checkpoint but no {CONFIG}; move it away by hand")
    total = int(read_config(run_dir)["total_steps"])
    step = checkpoint_step(run_dir)
    return ("finished" if step >= total else "interrupted"), step, total


# --------------------------------------------------------------------------- invocations

def append_invocation(run_dir, record):
    """Add one process's record (command, steps, wall and CPU time, memory) to the run."""
    with open(os.path.join(run_dir, INVOCATIONS), "a") as f:
        f.write(json.dumps(record) + "\n")


def read_invocations(run_dir):
    """The records ``append_invocation`` wrote (oldest first)."""
    path = os.path.join(run_dir, INVOCATIONS)
    if not os.path.isfile(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]
