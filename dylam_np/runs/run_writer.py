"""Writing a run directory as training goes: ``RunWriter``, the one writer of the files
whose format ``run_dir.py`` defines (and whose readers check them).

Rows are appended and flushed as the run goes; a resumed run's CSVs are read and checked
first and cut back to its checkpoint, so they read as if the run had never stopped.
"""
import csv
import io
import os

import numpy as np

from ..core.nn import save_state
from .run_dir import (BEST, CONFIG, LOSSES, METRICS, RANGES, WEIGHTS, DamagedRunFile,
                      trim_torn, atomic_write, config_text, csv_headers, load_csv,
                      read_text, save_checkpoint)


def _fmt(x):
    if isinstance(x, (float, np.floating)):
        return "" if np.isnan(x) else repr(float(x))
    return str(x)


def _resume_rows(path, header, resume_step):
    """The rows of ``path`` (as written, strings) that a run resumed at ``resume_step``
    keeps, and whether its last line was torn (written without its newline: a kill during a
    write). ``DamagedRunFile`` if the file is missing or ``load_csv`` refuses it (another
    header, a malformed row)."""
    if not os.path.isfile(path):
        raise DamagedRunFile(path, "is missing: a resumed run needs every file it wrote "
                                   "(restore it, or start the run again in a new directory)")
    load_csv(path, header)  # the checks every reader makes
    text = read_text(path)
    complete = text[:text.rfind("\n") + 1]  # read_text(complete_lines=True), from one read
    torn = len(complete) < len(text)
    rows = list(csv.reader(io.StringIO(complete, newline="")))[1:]
    return [r for r in rows if float(r[0]) <= resume_step], torn


class _Csv:
    def __init__(self, path, header, rows=None):
        """A new CSV with ``header``; ``rows`` (a resumed run's kept rows) written first."""
        self.path, self.header = path, list(header)
        text = io.StringIO()
        w = csv.writer(text)
        w.writerow(self.header)
        w.writerows(rows or [])
        atomic_write(path, text.getvalue().encode())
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
        trim_torn(self.path)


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
        self.seed = config.get("seed")  # best.npz says whose policy it is, as a checkpoint does
        os.makedirs(out_dir, exist_ok=True)
        self.success_key = success_key
        self.loss_names = list(loss_names)
        headers = csv_headers(reward_names, weight_names, success_key, self.loss_names,
                              log_ranges)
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
        atomic_write(os.path.join(out_dir, CONFIG), config_text(config).encode())
        self.metrics, self.weights, self.losses = files[METRICS], files[WEIGHTS], files[LOSSES]
        self.ranges = files.get(RANGES)
        self._files = list(files.values())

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
        state = {"actor": actor_state, "step": int(step), "mean_return": float(mean_return)}
        if self.seed is not None:
            state["counters"] = {"seed": self.seed}
        save_state(os.path.join(self.dir, BEST), state)

    def flush(self):
        for f in self._files:
            f.flush()

    def close(self):
        for f in self._files:
            f.close()
