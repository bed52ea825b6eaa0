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
    *.png               figures drawn from the CSVs at the end (``plots.plot_run``)

Rows are appended and flushed as the run goes; ``RunWriter(..., resume_step=S)`` drops any
row written after the checkpoint at step ``S`` (a run killed between two checkpoints), so a
resumed run's files read as if it had never stopped. Every other module reads and writes
these files through the functions here.
"""
import csv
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


class _Csv:
    def __init__(self, path, header, resume_step=None):
        self.path, self.header = path, list(header)
        if resume_step is not None and os.path.exists(path):
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
            if rows and rows[0] != self.header:
                raise ValueError(f"{path} has columns {rows[0]}, expected {self.header}")
            keep = [r for r in rows[1:] if r and int(float(r[0])) <= resume_step]
            with open(path, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(self.header)
                w.writerows(keep)
        else:
            with open(path, "w", newline="") as f:
                csv.writer(f).writerow(self.header)
        self.file = open(path, "a", newline="")
        self.writer = csv.writer(self.file)

    def write(self, row):
        self.writer.writerow([_fmt(x) for x in row])

    def flush(self):
        self.file.flush()

    def close(self):
        self.file.close()


class RunWriter:
    """Writes a run directory as training goes (see the module docstring).

    ``reward_names`` name the logged components (``return_<name>`` columns),
    ``weight_names`` the weights (``lambda_<name>``; default the same), ``loss_names`` the
    columns of ``losses.csv``; ``success_key`` adds the success column; ``log_ranges``
    adds ``ranges.csv`` (``rmin_<name>``, ``rmax_<name>``).
    """

    def __init__(self, out_dir, config, reward_names, loss_names, success_key=None,
                 resume_step=None, weight_names=None, log_ranges=False):
        self.dir = out_dir
        os.makedirs(out_dir, exist_ok=True)
        self.success_key = success_key
        # written on resume too: a resumed run may have been given a new --total-steps
        with open(os.path.join(out_dir, CONFIG), "w") as f:
            f.write(config_text(config))
        success_cols = [success_key] if success_key else []
        self.metrics = _Csv(os.path.join(out_dir, METRICS),
                            ["step", "original_return"] + [f"return_{n}" for n in reward_names]
                            + ["length"] + success_cols, resume_step)
        self.weights = _Csv(os.path.join(out_dir, WEIGHTS),
                            ["step"] + [f"lambda_{n}" for n in (weight_names or reward_names)],
                            resume_step)
        self.losses = _Csv(os.path.join(out_dir, LOSSES), ["step"] + list(loss_names),
                           resume_step)
        self.loss_names = list(loss_names)
        names = weight_names or reward_names
        self.ranges = (_Csv(os.path.join(out_dir, RANGES), ["step"] + [f"rmin_{n}" for n in names]
                            + [f"rmax_{n}" for n in names], resume_step) if log_ranges else None)
        self._files = [f for f in (self.metrics, self.weights, self.losses, self.ranges) if f]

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
