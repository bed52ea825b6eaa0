"""Sweeps of soccer runs, one process per run: ``python -m dylam_np.sweep``.

Examples::

    python -m dylam_np.sweep soccer-grid --seeds 3 --workers 2 --total-steps 1000000
    python -m dylam_np.sweep soccer-grid --only Balanced,DyLam --seeds 1 --total-steps 200
    python -m dylam_np.sweep soccer-tau --seeds 3 --workers 2
    python -m dylam_np.sweep soccer-tau --seeds 3 --dry-run     # what it would do, nothing run
    python -m dylam_np.sweep soccer-grid --preset soccer-table2 --backend ray --address auto
    python -m dylam_np.thesis_figures runs/sweep_soccer_grid     # the figures, from the files

The sweeps themselves (Table 1's grid, the smoothing ablation) are data in
``experiments.py``. Every (experiment, seed) is its own process running the real command
line, ``python -m dylam_np.train soccer --weighting ... --seed S --total-steps N --quiet
--out DIR/<experiment>__<seed>``, at most ``--workers`` at a time, every experiment's seed 1
before any seed 2; with ``--backend ray`` each is a Ray task that runs the same command on
some node of a cluster (``sweep_ray.py``). Rerunning the same command is safe: each run
directory's state (``run_dir.run_state``) decides whether it is skipped, resumed, extended
or started again; the table of states, the files the runner adds (``train.log``,
``invocations.jsonl``) and how Ctrl-C and SIGTERM reach the children are in
``docs/experiments.md``. Each run directory is locked (``locking.py``) from before the
runner looks at it until its child ends, and the child holds the same lock.
Prints one line per run as it is skipped, started, resumed or ends, then a table of the goal
score and Move return per experiment. Bad input exits with code 2 and one line on stderr,
before anything is written. ``--dry-run`` makes the same checks, takes no lock, starts and
writes nothing, and prints each run's directory, what the runner would do with it (the
line it would log: started, resumed, extended, skipped, FAILED) and its command line (a new
run's checked as ``train`` checks it); exit code 1 if a run would fail.
"""
import argparse
import math
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from .config import PRESETS, ArgumentParser, UsageError, nonblank, positive_int, report
from .experiments import (DEFAULT_OUT, GOAL_WINDOW, SWEEPS, Experiment, mean_stderr,
                          summarise_run)
from .locking import LOCK, DirLock, refuse_if_locked, refuse_shipped
from .run_dir import CONFIG, append_invocation, read_config, read_tables, run_state
from .train import EXIT_SIGINT, EXIT_SIGTERM, PARENT_ENV

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOCCER_PRESETS = ("soccer", "soccer-table2")


@dataclass
class Job:
    """One (experiment, seed): a run directory and the budget it should reach."""

    experiment: Experiment
    seed: int
    run_dir: str
    total_steps: int
    result: dict = field(default_factory=dict)
    preset: str = "soccer"
    """The preset of ``python -m dylam_np.train`` a new run starts from."""
    checkpoint_every: int = None
    """``--checkpoint-every`` of a new run; None keeps train's default."""

    @property
    def name(self):
        return os.path.basename(os.path.normpath(self.run_dir))


def make_jobs(experiments, seeds, out_dir, total_steps, preset="soccer", checkpoint_every=None):
    """Jobs ``out_dir/<experiment>__<seed>``, seed by seed: every experiment's first seed
    runs before any second seed, so a sweep stopped early can already be plotted whole."""
    return [Job(e, s, os.path.abspath(os.path.join(out_dir, f"{e.name}__{s}")), total_steps,
                preset=preset, checkpoint_every=checkpoint_every)
            for s in seeds for e in experiments]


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


def check_job(job, log=print):
    """What a run directory's state settles before any process runs: the result of a job
    that needs none (``skipped``, or ``failed`` for a directory holding another run or one
    that cannot be read), else None. ``run_job`` starts with it; so does the Ray backend."""
    def done(status, **extra):
        job.result = {"status": status, "name": job.name, **extra}
        return job.result

    try:
        state, step, total = run_state(job.run_dir)
        if os.path.isfile(os.path.join(job.run_dir, CONFIG)):
            saved = read_config(job.run_dir)
            why = job.experiment.conflicts_with(saved, job.seed, job.preset)
            if why:
                log(f"{job.name:<18} FAILED   {job.run_dir} holds another run ({why}); "
                    "left alone")
                return done("failed", returncode=None)
        if state in ("finished", "interrupted"):  # neither skip nor resume a damaged run
            read_tables(job.run_dir, saved)
    except (OSError, ValueError, KeyError) as e:
        log(f"{job.name:<18} FAILED   cannot read {job.run_dir}: {e}")
        return done("failed", returncode=None)
    target = job.total_steps if total is None else max(total, job.total_steps)
    if state in ("finished", "interrupted") and step >= target:
        log(f"{job.name:<18} skipped  (finished: {step:,}/{target:,} steps)")
        return done("skipped", returncode=0, start_step=step, end_step=step)
    return None


def remove_if_broken(job, log=print):
    """Empty a run directory killed before its first checkpoint (it starts again); its
    lock file, which the caller holds, stays."""
    if run_state(job.run_dir)[0] == "broken":
        for name in os.listdir(job.run_dir):
            path = os.path.join(job.run_dir, name)
            if name == LOCK:
                continue
            if os.path.isdir(path) and not os.path.islink(path):
                shutil.rmtree(path)
            else:
                os.remove(path)
        log(f"{job.name:<18} removed  {job.run_dir} (config.json but no checkpoint: "
            "killed before its first checkpoint)")


def run_job(job, stop=None, log=print, started=None, note=None):
    """Bring one run directory to ``job.total_steps`` with the real command line.

    Returns (and stores in ``job.result``) a dict with ``status`` (``skipped``, ``finished``,
    ``interrupted``, ``failed``, ``not started``), ``returncode`` and, if a child ran, its
    ``wall_s``, ``cpu_s``, ``max_rss_kb``, ``start_step`` and ``end_step``. ``started(proc)``
    is called with the child once it runs; ``note`` (a dict) is added to its record in
    ``invocations.jsonl``.
    """
    def done(status, **extra):
        job.result = {"status": status, "name": job.name, **extra}
        return job.result

    if stop is not None and stop.is_set():
        log(f"{job.name:<18} not started (interrupted)")
        return done("not started", returncode=None)
    try:  # the run directory's lock, held from here on and handed to the child
        lock = DirLock(job.run_dir, tidy=True).acquire()
    except UsageError as e:
        log(f"{job.name:<18} FAILED   {e}")
        return done("failed", returncode=None)
    try:
        return _run_locked(job, lock, stop, log, started, note, done)
    finally:
        lock.release()


def plan_job(job):
    """What the runner does with a job ``check_job`` left open: ``(action, cmd, news,
    step)``, the action ``started``, ``resumed`` or ``extended``, the command line of its
    child, the line logged and the step it starts from."""
    state, step, total = run_state(job.run_dir)
    target = job.total_steps if total is None else max(total, job.total_steps)
    train = [sys.executable, "-m", "dylam_np.train"]
    if state in ("finished", "interrupted"):
        cmd = train + ["--resume", job.run_dir, "--quiet"]
        if target > total:
            cmd += ["--total-steps", str(target)]
        action = "extended" if state == "finished" else "resumed"
        return action, cmd, f"{action:<8} at step {step:,} of {target:,}", step
    cmd = train + [job.preset, *job.experiment.train_args(), "--seed", str(job.seed),
                   "--total-steps", str(job.total_steps), "--quiet", "--out", job.run_dir]
    if job.checkpoint_every is not None:
        cmd += ["--checkpoint-every", str(job.checkpoint_every)]
    return "started", cmd, f"started  ({job.total_steps:,} steps)", 0


def dry_run_job(job):
    """What ``run_job`` would do with ``job``, found without its lock and writing nothing:
    the lines to print and whether it would fail. A new run's command line is checked as
    the child checks it (``train.check``); a resumed child checks its files as it starts."""
    from . import config as cli
    from .train import check
    lines = []
    try:
        refuse_if_locked(job.run_dir)
    except UsageError as e:
        return [f"{job.name:<18} FAILED   {e}"], True
    settled = check_job(job, lines.append)
    if settled is not None:
        return lines + [f"{'':<18} {job.run_dir}"], settled["status"] == "failed"
    action, cmd, news, _ = plan_job(job)
    if run_state(job.run_dir)[0] == "broken":
        news += (f"; first removes the files in {job.run_dir} (config.json but no "
                 "checkpoint: killed before its first checkpoint)")
    elif action == "started":
        try:
            check(cli.train_parser().parse_args(cmd[3:]))
        except (UsageError, ValueError) as e:
            return [f"{job.name:<18} FAILED   its command would be refused: {e}"], True
    return [f"{job.name:<18} {news}", f"{'':<18} {job.run_dir}",
            f"{'':<18} $ {shlex.join(cmd)}"], False


def _run_locked(job, lock, stop, log, started, note, done):
    """``run_job``'s work, once it holds the run directory's lock."""
    settled = check_job(job, log)
    if settled is not None:
        return settled
    action, cmd, news, step = plan_job(job)

    if stop is not None and stop.is_set():
        log(f"{job.name:<18} not started (interrupted)")
        return done("not started", returncode=None)
    remove_if_broken(job, log)
    log(f"{job.name:<18} {news}")
    os.makedirs(job.run_dir, exist_ok=True)
    log_path = os.path.join(job.run_dir, "train.log")
    with open(log_path, "ab") as log_file:
        log_file.write(f"\n$ {' '.join(cmd)}\n".encode())
        log_file.flush()
        t0 = time.perf_counter()
        started_at = time.strftime("%Y-%m-%dT%H:%M:%S")
        # its own session: a terminal's Ctrl-C reaches the sweep alone, which passes it on
        # once (run_jobs); the child holds the directory's lock through the inherited file,
        # and stops by itself should the sweep die (train.PARENT_ENV)
        env = dict(os.environ, **lock.inherit_env(), **{PARENT_ENV: str(os.getpid())})
        proc = subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=log_file,
                                stderr=subprocess.STDOUT, pass_fds=(lock.fd,), env=env,
                                start_new_session=True)
        proc.signalled = False  # set by whoever passes a signal on to it
        if started is not None:
            started(proc)
        if (stop is not None and stop.is_set() and getattr(stop, "time", math.inf) < t0
                and not proc.signalled):
            # Ctrl-C came in the instant between the check above and this child's birth,
            # so the child missed it: pass it on
            proc.signalled = True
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
              "cpu_s": usage.ru_utime + usage.ru_stime, "max_rss_kb": usage.ru_maxrss,
              **(note or {})}
    append_invocation(job.run_dir, record)
    at = "?" if end_step is None else f"{end_step:,}"
    made = (end_step or 0) - step
    speed = f"{made / wall:,.0f} steps/s, " if wall > 0 and made > 0 else ""
    measured = f"{speed}peak RSS {usage.ru_maxrss / 1024:,.0f} MB"
    if code == 0:
        log(f"{job.name:<18} finished {at} steps in {_clock(wall)} ({measured})")
        status_name = "finished"
    elif code in (EXIT_SIGINT, EXIT_SIGTERM):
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


class Stop(threading.Event):
    """``run_job``'s ``stop``: set, with the time, when the sweep is interrupted."""
    time = math.inf

    def set(self):
        self.time = time.perf_counter()
        super().set()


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

    stop = Stop()
    children, children_lock = [], threading.Lock()

    def on_signal(signum, frame):  # start no new run; pass the signal to the running ones
        if not stop.is_set():
            stop.set()
            print(f"\n{signal.Signals(signum).name}: starting no new run; waiting for the "
                  "running ones to write their checkpoints", flush=True)
        with children_lock:
            for proc in children:
                if proc.returncode is None:  # not reaped yet, so the pid is still its own
                    proc.signalled = True
                    proc.send_signal(signum)

    def started(proc):  # a child born after the signal was passed on gets it now, once
        with children_lock:
            children.append(proc)
            if stop.is_set() and not proc.signalled:
                proc.signalled = True
                proc.send_signal(signal.SIGINT)

    in_main = threading.current_thread() is threading.main_thread()
    old = ({sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
           if in_main else {})
    try:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_job, job, stop, say, started) for job in jobs]
            pending = set(futures)
            while pending:  # a timeout, so the signal handler runs promptly
                _, pending = wait(pending, timeout=0.5)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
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

def _pm(mean, se, fmt="{:+.3f}"):
    if not np.isfinite(mean):
        return "n/a"
    return fmt.format(mean) + (" +- " + fmt.format(se).lstrip("+") if np.isfinite(se) else "")


def summary_table(jobs, window=GOAL_WINDOW):
    """Lines of the final table: per experiment, mean over seeds +- standard error. A run
    with a damaged file is left out of its row (its metrics) or of the finished count (its
    checkpoint), and a line after the table names the file and what is wrong."""
    by_exp = {}
    for job in jobs:
        by_exp.setdefault(job.experiment.name, []).append(job)
    lines = [f"mean over seeds +- standard error; each seed: mean of its last {window} episodes",
             f"{'experiment':<15}{'finished':>9}{'episodes':>10}{'goal score':>20}"
             f"{'Move return':>20}"]
    damaged = []
    for name, exp_jobs in by_exp.items():
        rows, done = [], 0
        for j in exp_jobs:
            try:
                rows.append(summarise_run(j.run_dir, window))
                state = run_state(j.run_dir)
            except (OSError, ValueError, KeyError) as e:  # run_dir.DamagedRunFile among them
                damaged.append(f"{j.name:<15} left out: {e}")
                continue
            done += state[0] == "finished" and state[1] >= j.total_steps
        episodes = min((r["episodes"] for r in rows), default=0)
        lines.append(f"{name:<15}{f'{done}/{len(exp_jobs)}':>9}{episodes:>10}"
                     f"{_pm(*mean_stderr([r['goal'] for r in rows])):>20}"
                     f"{_pm(*mean_stderr([r['move'] for r in rows])):>20}")
    return lines + damaged


# --------------------------------------------------------------------------- command line

def add_backend_options(p):
    """Where the runs go: processes here, or Ray tasks (``sweep_ray.py``)."""
    p.add_argument("--workers", type=positive_int, default=None,
                   help="runs at a time (default 2); with --backend ray and no --address, the "
                        "local Ray instance's CPUs are workers x cpus-per-run (default all)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local (default): processes on this machine; ray: one Ray task per "
                        "run (pip install -r requirements-ray.txt)")
    p.add_argument("--address", help="ray: the cluster's HOST:PORT, as `ray start --head` "
                   "prints it, or auto (default: a local Ray instance)")
    p.add_argument("--cpus-per-run", type=positive_int, default=None,
                   help="ray: CPUs each run reserves on its node (default 1)")
    p.add_argument("--sync-every", type=float, default=None, metavar="SECONDS",
                   help="ray: seconds between checkpoints sent back while a run trains "
                        "(default 300; 0: every checkpoint)")


class LocalBackend:
    """``run_jobs`` on this machine, ``workers`` at a time."""

    def __init__(self, workers):
        self.workers = workers
        self.where = f"{workers} at a time"

    def run(self, jobs, log=None):
        return run_jobs(jobs, self.workers, log)

    def close(self):
        pass


def check_backend(args):
    """UsageError for options of the other backend or that do not go together, and for
    Ray: Ray missing or no cluster at HOST:PORT (``sweep_ray.check_address``). Starts and
    joins nothing: where the runs would go, in words."""
    if args.backend == "local":
        for flag in ("address", "cpus_per_run", "sync_every"):
            if getattr(args, flag) is not None:
                raise UsageError(f"--{flag.replace('_', '-')} is only used with --backend ray")
        return f"{args.workers or 2} at a time"
    if args.sync_every is not None and not args.sync_every >= 0:
        raise UsageError(f"--sync-every: expected seconds >= 0, got {args.sync_every}")
    if args.address is not None and args.workers is not None:
        raise UsageError("--workers sizes a local Ray instance; with --address the cluster's "
                         "CPUs and --cpus-per-run decide how many runs go at a time")
    from .sweep_ray import check_address  # here, so that the package never needs Ray
    check_address(args.address)
    return (f"one Ray task of {args.cpus_per_run or 1} CPU(s) per run on "
            + ("a local Ray instance" if args.address is None else
               f"the cluster at {args.address}"))


def open_backend(args):
    """The backend the options name, connected; UsageError (before anything is written) for
    what ``check_backend`` refuses or a cluster that cannot be joined."""
    check_backend(args)
    if args.backend == "local":
        return LocalBackend(args.workers or 2)
    from .sweep_ray import RayBackend
    return RayBackend(args.address, args.cpus_per_run or 1, args.workers,
                      300.0 if args.sync_every is None else args.sync_every)


def build_parser():
    p = ArgumentParser(prog="python -m dylam_np.sweep", description=__doc__.split("\n")[0],
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", choices=sorted(SWEEPS), help="which sweep")
    p.add_argument("--seeds", type=positive_int, default=3, help="seeds 1..N (default 3)")
    p.add_argument("--preset", choices=SOCCER_PRESETS, default="soccer",
                   help="the train preset of every run: soccer (default; this project's "
                        "settings, 1M steps) or soccer-table2 (Table 2's, 8M steps)")
    p.add_argument("--total-steps", type=positive_int, default=None,
                   help="environment steps per run (default: the preset's)")
    p.add_argument("--checkpoint-every", type=positive_int, default=None,
                   help="steps between a new run's checkpoints (default train's, 100000)")
    p.add_argument("--out", type=nonblank, help="directory of the run directories (default "
                   "runs/sweep_soccer_grid or runs/sweep_soccer_tau; with --preset "
                   "soccer-table2, runs/sweep_soccer_grid_table2 and so on)")
    p.add_argument("--only", help="comma-separated experiment names to run (default all)")
    p.add_argument("--dry-run", action="store_true", help="check everything, print each run's "
                   "directory, what the runner would do with it (start, resume, extend, skip "
                   "or fail) and its command line; write nothing, start nothing (exit 1 if a "
                   "run would fail)")
    add_backend_options(p)
    return p


def _jobs(args, experiments, out):
    total = args.total_steps or PRESETS[args.preset]["total_steps"]
    return total, make_jobs(experiments, range(1, args.seeds + 1), out, total, args.preset,
                            args.checkpoint_every)


def dry_run(args, experiments, out, where):
    """``--dry-run``: the sweep's own checks without its lock (``refuse_if_locked``, the
    directory writable), then each run as ``dry_run_job`` finds it. Exit code 0, or 1 if a
    run would fail; UsageError if the sweep itself would be refused."""
    from .config import check_out_dir
    refuse_if_locked(out)
    check_out_dir(out)
    total, jobs = _jobs(args, experiments, out)
    print(f"dry run of sweep {args.sweep}: {len(experiments)} experiments x {args.seeds} "
          f"seeds = {len(jobs)} runs of {total:,} steps ({args.preset} preset), {where} -> "
          f"{out}; nothing is written or started")
    failed = 0
    for job in jobs:
        lines, fails = dry_run_job(job)
        failed += fails
        print("\n".join(lines))
    print(f"{len(jobs)} runs: {failed} would fail" if failed else f"{len(jobs)} runs: valid")
    return 1 if failed else 0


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
        default_out = DEFAULT_OUT[args.sweep] + ("" if args.preset == "soccer" else "_table2")
        out = os.path.abspath(args.out or default_out)
        refuse_shipped(out)
        if args.dry_run:
            return dry_run(args, experiments, out, check_backend(args))
        backend = open_backend(args)
        try:  # one sweep per directory (each run's own lock is taken as it starts)
            sweep_lock = DirLock(out).acquire()
        except UsageError:
            backend.close()
            raise
    except UsageError as e:
        return report(parser.prog, e)
    total, jobs = _jobs(args, experiments, out)
    try:
        print(f"sweep {args.sweep}: {len(experiments)} experiments x {args.seeds} seeds = "
              f"{len(jobs)} runs of {total:,} steps ({args.preset} preset), {backend.where} "
              f"-> {out}", flush=True)
        t0 = time.perf_counter()
        results, interrupted = backend.run(jobs)
    finally:
        backend.close()
        sweep_lock.release()
    counts = {}
    for r in results:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    retries = sum(r.get("retries", 0) for r in results)
    print(f"\n{len(jobs)} runs in {_clock(time.perf_counter() - t0)}: "
          + ", ".join(f"{n} {s}" for s, n in counts.items())
          + (f"; {retries} {'retry' if retries == 1 else 'retries'} after a lost node"
             if retries else ""))
    print("\n".join(summary_table(jobs)))
    if interrupted:
        print("interrupted: rerun the same command to resume", file=sys.stderr)
        return 130
    if counts.get("failed"):
        failed = [r["name"] for r in results if r["status"] == "failed"]
        print(f"{parser.prog}: error: {len(failed)} of {len(jobs)} runs failed "
              f"({', '.join(failed)}); their lines above say why", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
