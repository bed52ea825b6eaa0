"""The run directory, the one owner of its format: results are files, not screens.

A run directory holds::

    config.json         every setting of the run (enough to resume it)
    metrics.csv         one row per finished episode: step, original return, each component's
                        return, length, and the success flag (``landed`` or ``goal``)
    weights.csv         step and each lambda_i, once per weight update
    ranges.csv          step and each R_min_i, R_max_i whenever ``--ranges auto`` revises them
    losses.csv          step and each loss, once per iteration
    checkpoint.npz      networks, optimiser, weighting and RNG state (``core.nn.save_state``)
    best.npz            the policy (actor) when the 100-episode mean return was at its best,
                        with that mean and its step
    invocations.jsonl   one line per process the sweep runner started on it (``sweep.py``)
    train.log           that process's output (``sweep.py``)
    .lock               while a process writes the directory: its lock (``locking.py``)
    *.png               figures drawn from the CSVs at the end (``runs.run_plots.plot_run``)

Rows are appended and flushed as the run goes (``runs.run_writer.RunWriter``, which writes what
is defined here); ``RunWriter(..., resume_step=S)`` drops any row written after the
checkpoint at step ``S`` (a run killed between two checkpoints) and a torn last line, so a
resumed run's files read as if it had never stopped; ``history``
rebuilds the 100-episode window and best mean it continues with. Checkpoints and
``config.json`` are written atomically (a temporary file renamed into place). Every other module reads and writes
these files through the functions here.

Reading. Every reader (``read_config``, ``read_table``/``load_csv``, ``load_checkpoint``,
``best_so_far``, ``checkpoint_step``, ``run_state``, ``read_invocations``; ``check_run``
reads them all) raises ``DamagedRunFile``, a ``NotARunDirectory`` and so a ``ValueError``,
whose message is one line naming the file and what is wrong, for a file that is there but
is not what is written here: a ``.npz`` that is empty, truncated, not an archive or lacks
``actor`` and its step; a ``config.json`` that is not a JSON object or has a setting of the
wrong type or value (``runs.run_format.CONFIG_FIELDS``); a CSV whose header is not the one the
run's ``config.json`` gives, or with a row of the wrong length, a cell that is not a number
or empty, a missing step or a step lower than the row before. Readers never write. They
tolerate one thing: a last line without its newline (a row being written, or torn by a
kill) in a CSV or ``invocations.jsonl`` is left out. A missing file is ``NotARunDirectory``
(config, checkpoint) or None (a CSV, ``best.npz``). The shapes inside a checkpoint are
checked by the agent's ``load_state_dict`` before it assigns anything.

A *summary* (``run_summary``, ``docs/data``) is in this format, already smoothed: CSVs and a
``config.json`` without ``out`` (``is_summary``), no checkpoint.
"""
import json
import os

import numpy as np

from ..core.nn import load_state, save_state
from .run_format import (NEEDS, NPZ_ERRORS, RUN_KEYS, DamagedRunFile, NotARunDirectory,  # noqa: F401
                         check_config, check_state_file, load_csv, parse_config, read_bytes,
                         read_text)

CONFIG, CHECKPOINT, BEST = "config.json", "checkpoint.npz", "best.npz"
METRICS, WEIGHTS, LOSSES, RANGES = "metrics.csv", "weights.csv", "losses.csv", "ranges.csv"
INVOCATIONS = "invocations.jsonl"


# --------------------------------------------------------------------------- writing

def config_text(config):
    """The text of ``config.json``."""
    return json.dumps(config, indent=2, sort_keys=True)


def atomic_write(path, data):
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


def csv_headers(reward_names, weight_names=None, success_key=None, loss_names=None,
                ranges=False):
    """The header of each CSV of a run, ``{name: columns}``: what ``RunWriter`` writes and
    what the readers check (``table_columns``). ``weight_names`` default to
    ``reward_names``; ``losses.csv`` is there with ``loss_names``, ``ranges.csv`` with
    ``ranges``."""
    names = weight_names or reward_names
    headers = {
        METRICS: ["step", "original_return", *[f"return_{n}" for n in reward_names], "length",
                  *([success_key] if success_key else [])],
        WEIGHTS: ["step", *[f"lambda_{n}" for n in names]],
    }
    if loss_names is not None:
        headers[LOSSES] = ["step", *loss_names]
    if ranges:
        headers[RANGES] = ["step", *[f"rmin_{n}" for n in names], *[f"rmax_{n}" for n in names]]
    return headers


# --------------------------------------------------------------------------- reading

def table_columns(config, name):
    """``(columns, required)`` of the CSV ``name`` of a run with ``config``: its exact header
    where the config settles it (None where not), and columns it must hold (``losses.csv``:
    the agent's losses; a summary adds columns)."""
    rewards = config.get("reward_names")
    trained = config.get("train_reward_names") or rewards
    if name in (METRICS, WEIGHTS, RANGES) and (rewards if name == METRICS else trained):
        return csv_headers(rewards or trained, trained, config.get("success_key"),
                           ranges=True)[name], ()
    if name == LOSSES and config.get("algo") in ("ppo", "ddpg"):
        from ..core.ddpg import DDPG
        from ..core.ppo import PPO
        return None, {"ppo": PPO, "ddpg": DDPG}[config["algo"]].loss_names
    return None, ()


def read_table(run_dir, name, required=(), config=None):
    """A CSV of a run (``metrics.csv``, ``weights.csv``, ``losses.csv``, ``ranges.csv``),
    its header checked against ``config`` (default: the run's ``config.json``, if it has
    one) and holding ``required``; None if the run has no such file."""
    path = os.path.join(run_dir, name)
    if not os.path.isfile(path):
        return None
    if config is None and os.path.isfile(os.path.join(run_dir, CONFIG)):
        config = read_config(run_dir)
    columns, needed = table_columns(config or {}, name)
    return load_csv(path, columns, tuple(needed) + tuple(required))


def read_tables(run_dir, config=None, names=(METRICS, WEIGHTS, LOSSES)):
    """``{name: read_table(...)}`` of tables every run has: ``DamagedRunFile`` for one that
    is missing as well as for one that is damaged."""
    tables = {}
    for name in names:
        tables[name] = read_table(run_dir, name, config=config)
        if tables[name] is None:
            raise DamagedRunFile(os.path.join(run_dir, name), "is missing; every run has it")
    return tables


def is_summary(config):
    """Whether a ``config.json`` is a summary's (``run_summary`` drops the run's ``out``)."""
    return "out" not in config


def read_config(run_dir, required=()):
    """The ``config.json`` of a run directory: ``NotARunDirectory`` if there is none,
    ``DamagedRunFile`` unless it is a JSON object whose settings are valid
    (``runs.run_format.check_config``) and has the ``required`` ones (``RUN_KEYS``: all a run has)."""
    path = os.path.join(run_dir, CONFIG)
    if not os.path.isfile(path):
        raise NotARunDirectory(f"{run_dir!r} has no {CONFIG} (is it a run directory?)")
    return parse_config(path, required)


# --------------------------------------------------------------------------- checkpoints

def checkpoint_path(run_dir):
    return os.path.join(run_dir, CHECKPOINT)


def has_checkpoint(run_dir):
    return os.path.isfile(checkpoint_path(run_dir))


def save_checkpoint(run_dir, state):
    """Write an agent's ``state_dict`` atomically (a crash never leaves half a file)."""
    save_state(checkpoint_path(run_dir), state)


def _read_npz(path, keys=None, needs=None):
    """The top-level ``keys`` (all: None) of a file ``core.nn.save_state`` wrote, checked to hold
    ``needs`` (default: all ``runs.run_format.NEEDS`` says it holds); ``DamagedRunFile`` for any
    other file."""
    needs = NEEDS[os.path.basename(path)] if needs is None else needs
    magic = read_bytes(path, 4)
    if not magic:
        raise DamagedRunFile(path, "is empty, expected a .npz archive (nn.save_state)")
    if magic != b"PK\x03\x04":
        raise DamagedRunFile(path, f"is not a .npz archive (nn.save_state); it starts with "
                                   f"{magic!r}")
    try:
        state = load_state(path, None if keys is None else {*keys, *needs})
    except NPZ_ERRORS as e:
        raise DamagedRunFile(path, f"cannot be read as a .npz of nn.save_state "
                                   f"(truncated or foreign? {type(e).__name__}: {e})")
    check_state_file(path, state, needs)
    return state


def load_checkpoint(run_dir, which="final", only=None):
    """The final checkpoint (``checkpoint.npz``) or, ``which="best"``, ``best.npz``; with
    ``only`` (top-level keys, e.g. ``["actor"]``) just those and the counters, without
    reading the rest (a DDPG checkpoint holds its replay buffer). ``NotARunDirectory`` if
    the file is missing, ``DamagedRunFile`` unless ``core.nn.save_state`` wrote it with an
    ``actor`` and its step (checked here; the shapes are the agent's ``load_state_dict``'s)."""
    name = {"final": CHECKPOINT, "best": BEST}[which]
    path = os.path.join(run_dir, name)
    if not os.path.isfile(path):
        why = ("(the run has not yet had 100 episodes)" if which == "best"
               else "(is it a run directory?)")
        raise NotARunDirectory(f"{run_dir!r} has no {name} {why}")
    return _read_npz(path, only)


def best_so_far(run_dir):
    """``(mean_return, step)`` of a run's ``best.npz``, or None if it has none."""
    path = os.path.join(run_dir, BEST)
    if not os.path.isfile(path):
        return None
    state = _read_npz(path, (), {"step": "int", "mean_return": "number"})
    return float(state["mean_return"]), int(state["step"])


def checkpoint_step(run_dir):
    """The ``global_step`` of a run's checkpoint, read without loading the rest."""
    return int(_read_npz(checkpoint_path(run_dir), (), {"global_step": "int"})["global_step"])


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
    key = success_column(metrics)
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
            mean = float(np.mean(per_episode[n - 100:n]))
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
    total = read_config(run_dir, required=("total_steps",))["total_steps"]
    step = checkpoint_step(run_dir)
    return ("finished" if step >= total else "interrupted"), step, total


def check_run(run_dir, config=None):
    """Read every file of a run directory as its reader does (``config.json``, the CSVs,
    ``checkpoint.npz``, ``best.npz``, ``invocations.jsonl``): ``DamagedRunFile`` at the first
    that is damaged or foreign. The agent's ``load_state_dict`` checks the shapes."""
    config = read_config(run_dir, RUN_KEYS) if config is None else config
    for name in (METRICS, WEIGHTS, LOSSES, RANGES):
        read_table(run_dir, name, config=config)
    for which, name in (("final", CHECKPOINT), ("best", BEST)):
        if os.path.isfile(os.path.join(run_dir, name)):
            load_checkpoint(run_dir, which)  # every entry: a zip checks each one's CRC
    read_invocations(run_dir)
    return config


def trim_torn(path):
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


# --------------------------------------------------------------------------- invocations

def append_invocation(run_dir, record):
    """Add one process's record (command, steps, wall and CPU time, memory) to the run; a
    record torn by a kill (no newline) is cut off first, as readers leave it out anyway."""
    path = os.path.join(run_dir, INVOCATIONS)
    if os.path.isfile(path):
        trim_torn(path)
    with open(path, "a") as f:
        f.write(json.dumps(record) + "\n")


def read_invocations(run_dir):
    """The records ``append_invocation`` wrote (oldest first); a last line without its
    newline is left out, and ``DamagedRunFile`` for a line that is not a JSON object."""
    path = os.path.join(run_dir, INVOCATIONS)
    if not os.path.isfile(path):
        return []
    records = []
    for n, line in enumerate(read_text(path, complete_lines=True).split("\n"), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as e:
            raise DamagedRunFile(path, f"line {n} is not JSON ({e.msg})")
        if not isinstance(record, dict):
            raise DamagedRunFile(path, f"line {n} holds a JSON {type(record).__name__}, "
                                       "expected an object (one process's record)")
        records.append(record)
    return records


def success_column(metrics):
    """The column of ``metrics.csv`` that flags a successful episode ("landed", "goal"), or
    None for an environment that reports none."""
    for key in ("landed", "goal"):
        if key in metrics:
            return key
    return None
