"""Runs of ``python -m dylam_np.train``, one process each, brought to a budget: what a sweep
(``sweep.py``), its Ray backend (``backend_ray.py``) and the benchmarks run experiments with.

A ``Job`` is one (experiment, seed) and its run directory. ``run_job`` takes the directory's
lock (``locking.py``), decides from its state (``runs.run_dir.run_state``) whether the run is
skipped, resumed, extended or started again (``check_job``, ``plan_job``), runs the real
command line in its own session with the lock handed down, and records what happened in
``invocations.jsonl``; ``run_jobs`` runs jobs a number at a time and passes Ctrl-C and
SIGTERM on to the children. ``docs/experiments.md`` has the table of states.
"""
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

from ..runs.errors import UsageError
from .sweeps import Experiment
from ..runs.locking import LOCK, DirLock, refuse_if_locked
from ..runs.run_dir import CONFIG, append_invocation, read_config, read_tables, run_state
from ..runs.stopping import EXIT_SIGINT, EXIT_SIGTERM, PARENT_ENV

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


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
    runs before any second seed, so a sweep stopped early can already be plotted whole.
    An experiment with its own ``preset`` runs with it instead of ``preset``."""
    return [Job(e, s, os.path.abspath(os.path.join(out_dir, f"{e.name}__{s}")), total_steps,
                preset=e.preset or preset, checkpoint_every=checkpoint_every)
            for s in seeds for e in experiments]


# --------------------------------------------------------------------------- running

def duration_text(seconds):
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
    the child checks it (``runs.train.check``); a resumed child checks its files as it starts."""
    from ..runs import options, run_config as cli
    from ..runs.train import check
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
            check(options.train_parser().parse_args(cmd[3:]))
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
        log(f"{job.name:<18} finished {at} steps in {duration_text(wall)} ({measured})")
        status_name = "finished"
    elif code in (EXIT_SIGINT, EXIT_SIGTERM):
        log(f"{job.name:<18} interrupted at step {at} after {duration_text(wall)} "
            "(checkpoint written; rerun to resume)")
        status_name = "interrupted"
    elif stop is not None and stop.is_set():  # Ctrl-C before the child's handler was set,
        # or a second Ctrl-C: a rerun resumes from the last checkpoint or starts afresh
        log(f"{job.name:<18} interrupted (exit code {code}) at step {at} after "
            f"{duration_text(wall)}; rerun to resume or restart it")
        status_name = "interrupted"
    else:
        log(f"{job.name:<18} FAILED   exit code {code} after {duration_text(wall)}; "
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
