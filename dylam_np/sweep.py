"""Sweeps of soccer runs, one process per run: ``python -m dylam_np.sweep``.

Examples::

    python -m dylam_np.sweep soccer-grid --seeds 3 --workers 2 --total-steps 1000000
    python -m dylam_np.sweep soccer-grid --only Balanced,DyLam --seeds 1 --total-steps 200
    python -m dylam_np.sweep soccer-tau --seeds 3 --workers 2
    python -m dylam_np.plot runs/sweep_soccer_grid          # the figures, from the files

Sweeps
------
``soccer-grid``  the 13 static weight vectors of Table 1 (Section 5.1.1, Figs. 8-12) and
                 DyLam with the soccer preset's settings (Section 5.2.2, Figs. 13-14):
                 14 experiments, run directories in ``runs/sweep_soccer_grid``.
``soccer-tau``   the smoothing ablation of Section 5.2.5 (Fig. 18): ``DyLam_tau0``
                 (``--tau 0``, no smoothing of Eq. 4.5) against ``DyLam_smooth``
                 (``--tau 0.99999``), in ``runs/sweep_soccer_tau``.

**The smoothed tau is Table 2's 0.99999.** In DDPG the weights move once per gradient step
(NOTES section 3, docs/errata.md item 6), and Table 2's "DyLam - Soft update 0.99999" is that
per-step factor, so ``Rbar`` forgets with a time constant of ``1 / (1 - tau) = 100,000``
gradient steps (half-life 69,000). With this project's DDPG settings (4 environment steps
per gradient step after a 10,000-step warm-up) a 1M-step run makes about 247,500 gradient
steps, so ``Rbar`` still remembers about 8% of the first full-queue mean at the end
(``0.99999 ** 247500``): the smoothing is strong relative to the run, somewhat stronger than
in the thesis's runs (Table 2: 20 environment steps per gradient step; Fig. 13's axis runs
to ~8M steps, i.e. ~400,000 gradient steps). ``DyLam`` of the grid sweep uses the soccer
preset's tau, 0 (the author code's value, NOTES section 1), so it is the same configuration
as ``DyLam_tau0``.

**Table 1 as printed.** :data:`TABLE_1` holds the thesis's values digit for digit. Ten rows
sum to 1 (to 4 decimals); the three rows ``Ball_double``, ``Energy_double`` and
``Goal_double`` (0.24, 0.44, 0.24, 0.24 in some order) sum to 1.16, and give the doubled
component 0.44 / 0.24 = 1.83 times the others' weight, where ``Move_double`` (0.40 / 0.20)
gives 2. The sweep runs the printed values. A common scale of all weights hardly matters to
DDPG (it scales the actor's gradient, which Adam normalises), so only the ratio differs
from a "double" reading, and by 8%.

Run management
--------------
Every (experiment, seed) is its own process running the real command line,
``python -m dylam_np.train soccer --weighting ... --seed S --total-steps N --quiet --out
DIR/<experiment>__<seed>``, at most ``--workers`` at a time (a thread pool waiting on child
processes), seed by seed (every experiment's seed 1 first, so a sweep stopped early can
already be plotted with every experiment in it). Rerunning the same command is safe; each
run directory's state decides:

============  =========================================================  ==================
state         on disk                                                    action
============  =========================================================  ==================
finished      ``checkpoint.npz`` with ``global_step >= total_steps``     skipped
              (``total_steps`` of ``config.json``)
interrupted   ``checkpoint.npz`` with ``global_step < total_steps``      ``--resume DIR``
broken        ``config.json`` but no checkpoint (killed before the       removed, started
              first one)                                                 again
fresh         neither                                                    started
============  =========================================================  ==================

A larger ``--total-steps`` than a finished run's extends it (``--resume DIR --total-steps
N``). A directory whose config is another experiment's (other weights, tau or seed) is left
alone and reported as a failure. Two files are added to each run directory: ``train.log``
(the child's output) and ``invocations.jsonl``, one line per child process: the step it
started and ended at, its wall time (``time.perf_counter`` around the child's lifetime,
start-up and final plots included), its CPU time and its peak resident memory, both from
``os.wait4``'s resource usage of that one child (correct with concurrent children, unlike
``RUSAGE_CHILDREN``, which mixes them). ``benchmarks/ddpg_soccer.py`` reads it.

Ctrl-C reaches the children too (they share the sweep's process group): each finishes its
iteration and writes a checkpoint; the sweep starts no new run and exits with code 130 once
they are done. Rerun the same command to resume. (From another shell, signal the whole
group, ``kill -INT -- -PGID``; signalling the sweep alone only stops it starting new runs,
and it waits for the running ones to end.)

Prints one line per run as it is skipped, started, resumed or ends (with wall time and
steps per second), then a table: per experiment, the mean over seeds (+- standard error) of
the goal score (mean of the ``goal`` column over the last 100 episodes) and of the Move
return over the last 100 episodes. Bad input exits with code 2 and one line on stderr,
before anything is written.
"""
import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from .train import UsageError, _Parser, _positive_int  # one-line errors, exit 2

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

COMPONENTS = ("Move", "Ball", "Energy", "Goal")

# Table 1 of the thesis, "Grid Search table for the static lambda vector" (Section 5.1.1):
# the weights of (Move, Ball, Energy, Goal), exactly as printed. The *_double rows of Ball,
# Energy and Goal sum to 1.16 in the thesis; see the module docstring.
TABLE_1 = {
    "Balanced":      (0.2500, 0.2500, 0.2500, 0.2500),
    "Move_double":   (0.4000, 0.2000, 0.2000, 0.2000),
    "Move_half":     (0.1428, 0.2857, 0.2857, 0.2857),
    "Move_null":     (0.0000, 0.3333, 0.3333, 0.3333),
    "Ball_double":   (0.2400, 0.4400, 0.2400, 0.2400),
    "Ball_half":     (0.2857, 0.1428, 0.2857, 0.2857),
    "Ball_null":     (0.3333, 0.0000, 0.3333, 0.3333),
    "Energy_double": (0.2400, 0.2400, 0.4400, 0.2400),
    "Energy_half":   (0.2857, 0.2857, 0.1428, 0.2857),
    "Energy_null":   (0.3333, 0.3333, 0.0000, 0.3333),
    "Goal_double":   (0.2400, 0.2400, 0.2400, 0.4400),
    "Goal_half":     (0.2857, 0.2857, 0.2857, 0.1428),
    "Goal_null":     (0.3333, 0.3333, 0.3333, 0.0000),
}

SMOOTH_TAU = 0.99999
"""DyLam's smoothing factor with smoothing (Table 2, per gradient step; module docstring)."""

GOAL_WINDOW = 100
"""Episodes averaged by the goal score and the Move return (the thesis's running mean)."""


@dataclass(frozen=True)
class Experiment:
    """One setting of the weighting, run for several seeds."""

    name: str
    weighting: str
    """``static`` or ``dylam``."""
    weights: tuple = None
    """The static weights (Move, Ball, Energy, Goal)."""
    tau: float = None
    """DyLam's smoothing factor; None keeps the soccer preset's."""

    def train_args(self):
        """The experiment's options of ``python -m dylam_np.train soccer``."""
        args = ["--weighting", self.weighting]
        if self.weights is not None:
            args += ["--weights", ",".join(repr(float(w)) for w in self.weights)]
        if self.tau is not None:
            args += ["--tau", repr(float(self.tau))]
        return args

    def conflicts_with(self, config, seed):
        """Why a run directory's ``config.json`` is not this experiment's, or None."""
        if config.get("weighting") != self.weighting:
            return f"weighting {config.get('weighting')!r}, expected {self.weighting!r}"
        if self.weights is not None and not np.allclose(config.get("weights") or [],
                                                        self.weights, rtol=0, atol=1e-12):
            return f"weights {config.get('weights')}, expected {list(self.weights)}"
        if self.tau is not None and not math.isclose(config.get("tau", math.nan), self.tau,
                                                     rel_tol=0, abs_tol=1e-15):
            return f"tau {config.get('tau')}, expected {self.tau}"
        if config.get("seed") != seed:
            return f"seed {config.get('seed')}, expected {seed}"
        return None


SWEEPS = {
    "soccer-grid": [Experiment(name, "static", w) for name, w in TABLE_1.items()]
                   + [Experiment("DyLam", "dylam")],
    "soccer-tau": [Experiment("DyLam_tau0", "dylam", tau=0.0),
                   Experiment("DyLam_smooth", "dylam", tau=SMOOTH_TAU)],
}
DEFAULT_OUT = {"soccer-grid": os.path.join("runs", "sweep_soccer_grid"),
               "soccer-tau": os.path.join("runs", "sweep_soccer_tau")}


@dataclass
class Job:
    """One (experiment, seed): a run directory and the budget it should reach."""

    experiment: Experiment
    seed: int
    run_dir: str
    total_steps: int
    result: dict = field(default_factory=dict)

    @property
    def name(self):
        return os.path.basename(os.path.normpath(self.run_dir))


def make_jobs(experiments, seeds, out_dir, total_steps):
    """Jobs ``out_dir/<experiment>__<seed>``, seed by seed: every experiment's first seed
    runs before any second seed, so a sweep stopped early can already be plotted whole."""
    return [Job(e, s, os.path.abspath(os.path.join(out_dir, f"{e.name}__{s}")), total_steps)
            for s in seeds for e in experiments]


# --------------------------------------------------------------------------- run state

def checkpoint_step(path):
    """The ``global_step`` of a checkpoint, read without loading the rest (a DDPG checkpoint
    holds the whole replay buffer). PPO keeps it at the top level, DDPG under
    ``counters/``; ``nn.save_state`` stores a Python int as a JSON string."""
    with np.load(path, allow_pickle=False) as data:
        for key in ("global_step", "counters/global_step"):
            for stored in (key, "json:" + key):
                if stored in data.files:
                    value = data[stored]
                    return int(json.loads(str(value)) if stored.startswith("json:") else value)
    raise ValueError(f"{path} holds no global_step")


def run_state(run_dir):
    """``(state, global_step, total_steps)`` of a run directory, state one of ``fresh``,
    ``broken``, ``interrupted``, ``finished`` (the table of the module docstring)."""
    config_path = os.path.join(run_dir, "config.json")
    ckpt_path = os.path.join(run_dir, "checkpoint.npz")
    has_config, has_ckpt = os.path.isfile(config_path), os.path.isfile(ckpt_path)
    if not has_ckpt:
        return ("broken" if has_config else "fresh"), None, None
    if not has_config:
        raise ValueError(f"{run_dir} has a checkpoint but no config.json; move it away by hand")
    with open(config_path) as f:
        total = int(json.load(f)["total_steps"])
    step = checkpoint_step(ckpt_path)
    return ("finished" if step >= total else "interrupted"), step, total


# --------------------------------------------------------------------------- running

def _clock(seconds):
    if seconds < 60:
        return f"{seconds:.1f}s"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{s // 60 % 60:02d}m{s % 60:02d}s"
    return f"{s // 60}m{s % 60:02d}s"


def _tail(path, lines=5):
    try:
        with open(path, errors="replace") as f:
            return "".join(f.readlines()[-lines:]).rstrip()
    except OSError:
        return ""


def read_invocations(run_dir):
    """The records ``run_job`` appended to ``invocations.jsonl`` (oldest first)."""
    path = os.path.join(run_dir, "invocations.jsonl")
    if not os.path.isfile(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def run_job(job, stop=None, log=print):
    """Bring one run directory to ``job.total_steps`` with the real command line.

    Returns (and stores in ``job.result``) a dict with ``status`` (``skipped``, ``finished``,
    ``interrupted``, ``failed``, ``not started``), ``returncode`` and, if a child ran, its
    ``wall_s``, ``cpu_s``, ``max_rss_kb``, ``start_step`` and ``end_step``.
    """
    def done(status, **extra):
        job.result = {"status": status, "name": job.name, **extra}
        return job.result

    try:
        state, step, total = run_state(job.run_dir)
        if os.path.isfile(os.path.join(job.run_dir, "config.json")):
            with open(os.path.join(job.run_dir, "config.json")) as f:
                why = job.experiment.conflicts_with(json.load(f), job.seed)
            if why:
                log(f"{job.name:<18} FAILED   {job.run_dir} holds another run ({why}); "
                    "left alone")
                return done("failed", returncode=None)
    except (OSError, ValueError, KeyError) as e:
        log(f"{job.name:<18} FAILED   cannot read {job.run_dir}: {e}")
        return done("failed", returncode=None)

    target = job.total_steps if total is None else max(total, job.total_steps)
    if state in ("finished", "interrupted") and step >= target:
        log(f"{job.name:<18} skipped  (finished: {step:,}/{target:,} steps)")
        return done("skipped", returncode=0, start_step=step, end_step=step)

    train = [sys.executable, "-m", "dylam_np.train"]
    if state in ("finished", "interrupted"):
        cmd = train + ["--resume", job.run_dir, "--quiet"]
        if target > total:
            cmd += ["--total-steps", str(target)]
        action = "extended" if state == "finished" else "resumed"
        news = f"{action:<8} at step {step:,} of {target:,}"
    else:
        cmd = train + ["soccer", *job.experiment.train_args(), "--seed", str(job.seed),
                       "--total-steps", str(job.total_steps), "--quiet", "--out", job.run_dir]
        action, step = "started", 0
        news = f"started  ({job.total_steps:,} steps)"

    if stop is not None and stop.is_set():
        log(f"{job.name:<18} not started (interrupted)")
        return done("not started", returncode=None)
    if state == "broken":
        shutil.rmtree(job.run_dir)
        log(f"{job.name:<18} removed  {job.run_dir} (config.json but no checkpoint: "
            "killed before its first checkpoint)")
    log(f"{job.name:<18} {news}")
    os.makedirs(job.run_dir, exist_ok=True)
    log_path = os.path.join(job.run_dir, "train.log")
    with open(log_path, "ab") as log_file:
        log_file.write(f"\n$ {' '.join(cmd)}\n".encode())
        log_file.flush()
        t0 = time.perf_counter()
        started_at = time.strftime("%Y-%m-%dT%H:%M:%S")
        proc = subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=log_file,
                                stderr=subprocess.STDOUT)
        if stop is not None and stop.is_set() and getattr(stop, "time", math.inf) < t0:
            # Ctrl-C came in the instant between the check above and this child's birth,
            # so the child missed it: pass it on
            proc.send_signal(signal.SIGINT)
        # os.wait4 reaps this one child and returns its own resource usage
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
    proc.returncode = code = os.waitstatus_to_exitcode(status)
    try:
        end_step = run_state(job.run_dir)[1]
    except (OSError, ValueError, KeyError):
        end_step = None
    record = {"action": action, "started_at": started_at, "cmd": cmd, "returncode": code,
              "start_step": step, "end_step": end_step, "wall_s": wall,
              "cpu_s": usage.ru_utime + usage.ru_stime, "max_rss_kb": usage.ru_maxrss}
    with open(os.path.join(job.run_dir, "invocations.jsonl"), "a") as f:
        f.write(json.dumps(record) + "\n")
    at = "?" if end_step is None else f"{end_step:,}"
    made = (end_step or 0) - step
    speed = f"{made / wall:,.0f} steps/s, " if wall > 0 and made > 0 else ""
    measured = f"{speed}peak RSS {usage.ru_maxrss / 1024:,.0f} MB"
    if code == 0:
        log(f"{job.name:<18} finished {at} steps in {_clock(wall)} ({measured})")
        status_name = "finished"
    elif code == 130:
        log(f"{job.name:<18} interrupted at step {at} after {_clock(wall)} "
            "(checkpoint written; rerun to resume)")
        status_name = "interrupted"
    elif stop is not None and stop.is_set():  # Ctrl-C before the child's handler was set,
        # or a second Ctrl-C: a rerun resumes from the last checkpoint or starts afresh
        log(f"{job.name:<18} interrupted (exit code {code}) at step {at} after "
            f"{_clock(wall)}; rerun to resume or restart it")
        status_name = "interrupted"
    else:
        log(f"{job.name:<18} FAILED   exit code {code} after {_clock(wall)}; "
            f"{log_path} ends:\n{_tail(log_path)}")
        status_name = "failed"
    return done(status_name, **record)


class _Interrupt:
    """SIGINT in the sweep: start no new run; the running children got it too."""

    def __init__(self):
        self._event = threading.Event()
        self.time = math.inf

    def is_set(self):
        return self._event.is_set()

    def __call__(self, signum=None, frame=None):
        if not self._event.is_set():
            self.time = time.perf_counter()
            self._event.set()
            print("\ninterrupt: starting no new run; waiting for the running ones to write "
                  "their checkpoints", file=sys.stderr, flush=True)


def run_jobs(jobs, workers, log=None):
    """Run ``jobs`` (``run_job`` each) at most ``workers`` at a time.

    Returns ``(results, interrupted)``: one result dict per job, in order, and whether a
    Ctrl-C (SIGINT) arrived or stopped a child.
    """
    lock = threading.Lock()

    def say(line):
        with lock:
            (log or print)(line)
            sys.stdout.flush()

    stop = _Interrupt()
    in_main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, stop) if in_main else None
    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_job, job, stop, say) for job in jobs]
            pending = set(futures)
            while pending:  # a timeout, so the signal handler runs promptly
                _, pending = wait(pending, timeout=0.5)
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    results = []
    for job, fut in zip(jobs, futures):
        try:
            results.append(fut.result())
        except Exception as e:  # a bug in run_job itself: report it, keep the others
            say(f"{job.name:<18} FAILED   {type(e).__name__}: {e}")
            results.append({"status": "failed", "name": job.name, "returncode": None})
    interrupted = stop.is_set() or any(r["status"] == "interrupted" for r in results)
    return results, interrupted


# --------------------------------------------------------------------------- summary

def summarise_run(run_dir, window=GOAL_WINDOW):
    """Goal score and Move return of a run: means over its last ``window`` episodes
    (NaN without episodes), with the episode count and the last logged step."""
    from .plots import load_csv
    path = os.path.join(run_dir, "metrics.csv")
    if not os.path.isfile(path):
        return {"goal": math.nan, "move": math.nan, "episodes": 0, "step": 0}
    m = load_csv(path)
    n = m["step"].size
    last = slice(max(0, n - window), n)
    return {"goal": float(np.mean(m["goal"][last])) if n else math.nan,
            "move": float(np.mean(m["return_Move"][last])) if n else math.nan,
            "episodes": int(n), "step": int(m["step"][-1]) if n else 0}


def mean_stderr(values):
    """Mean and standard error (std with ddof=1 over sqrt(n)) of the finite values; the
    error is NaN for fewer than two."""
    x = np.asarray([v for v in values if np.isfinite(v)], dtype=np.float64)
    if x.size == 0:
        return math.nan, math.nan
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size)) if x.size > 1 else math.nan


def _pm(mean, se, fmt="{:+.3f}"):
    if not np.isfinite(mean):
        return "n/a"
    return fmt.format(mean) + (" +- " + fmt.format(se).lstrip("+") if np.isfinite(se) else "")


def summary_table(jobs, window=GOAL_WINDOW):
    """Lines of the final table: per experiment, mean over seeds +- standard error."""
    by_exp = {}
    for job in jobs:
        by_exp.setdefault(job.experiment.name, []).append(job)
    lines = [f"mean over seeds +- standard error; each seed: mean of its last {window} episodes",
             f"{'experiment':<15}{'finished':>9}{'episodes':>10}{'goal score':>20}"
             f"{'Move return':>20}"]
    for name, exp_jobs in by_exp.items():
        rows = [summarise_run(j.run_dir, window) for j in exp_jobs]
        done = 0
        for j in exp_jobs:
            try:
                state = run_state(j.run_dir)
            except (OSError, ValueError, KeyError):
                continue
            done += state[0] == "finished" and state[1] >= j.total_steps
        episodes = min(r["episodes"] for r in rows)
        lines.append(f"{name:<15}{f'{done}/{len(exp_jobs)}':>9}{episodes:>10}"
                     f"{_pm(*mean_stderr([r['goal'] for r in rows])):>20}"
                     f"{_pm(*mean_stderr([r['move'] for r in rows])):>20}")
    return lines


# --------------------------------------------------------------------------- command line

def build_parser():
    p = _Parser(prog="python -m dylam_np.sweep", description=__doc__.split("\n")[0],
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", choices=sorted(SWEEPS), help="which sweep")
    p.add_argument("--seeds", type=_positive_int, default=3, help="seeds 1..N (default 3)")
    p.add_argument("--workers", type=_positive_int, default=2,
                   help="runs at a time (default 2, one per core of the reference machine)")
    p.add_argument("--total-steps", type=_positive_int, default=None,
                   help="environment steps per run (default: the soccer preset's, 1M)")
    p.add_argument("--out", help="directory of the run directories (default "
                   "runs/sweep_soccer_grid or runs/sweep_soccer_tau)")
    p.add_argument("--only", help="comma-separated experiment names to run (default all)")
    return p


def main(argv=None):
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        experiments = SWEEPS[args.sweep]
        if args.only is not None:
            wanted = [n.strip() for n in args.only.split(",") if n.strip()]
            known = [e.name for e in experiments]
            unknown = [n for n in wanted if n not in known]
            if unknown or not wanted:
                raise UsageError(f"--only: unknown experiment(s) "
                                 f"{', '.join(unknown) or '(none given)'} of sweep "
                                 f"{args.sweep} (known: {', '.join(known)})")
            experiments = [e for e in experiments if e.name in wanted]
    except UsageError as e:
        print(f"{parser.prog}: error: {e}", file=sys.stderr)
        return 2
    from .train import PRESETS
    total = args.total_steps or PRESETS["soccer"]["total_steps"]
    out = os.path.abspath(args.out or DEFAULT_OUT[args.sweep])
    jobs = make_jobs(experiments, range(1, args.seeds + 1), out, total)
    print(f"sweep {args.sweep}: {len(experiments)} experiments x {args.seeds} seeds = "
          f"{len(jobs)} runs of {total:,} steps, {args.workers} at a time -> {out}", flush=True)
    t0 = time.perf_counter()
    results, interrupted = run_jobs(jobs, args.workers)
    counts = {}
    for r in results:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    print(f"\n{len(jobs)} runs in {_clock(time.perf_counter() - t0)}: "
          + ", ".join(f"{n} {s}" for s, n in counts.items()))
    print("\n".join(summary_table(jobs)))
    if interrupted:
        print("interrupted: rerun the same command to resume", file=sys.stderr)
        return 130
    return 1 if counts.get("failed") else 0


if __name__ == "__main__":
    sys.exit(main())
