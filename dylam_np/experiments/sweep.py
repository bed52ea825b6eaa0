"""Sweeps of soccer runs, one process per run: ``python -m dylam_np.sweep``.

Examples::

    python -m dylam_np.sweep soccer-grid --seeds 3 --workers 2 --total-steps 1000000
    python -m dylam_np.sweep soccer-grid --only Balanced,DyLam --seeds 1 --total-steps 200
    python -m dylam_np.sweep soccer-tau --seeds 3 --workers 2
    python -m dylam_np.sweep soccer-tau --seeds 3 --dry-run     # what it would do, nothing run
    python -m dylam_np.sweep soccer-grid --preset soccer-table2 --backend ray --address auto
    python -m dylam_np.thesis_figures runs/sweep_soccer_grid     # the figures, from the files

The sweeps themselves (Table 1's grid, the smoothing ablation) are data in
``sweeps.py``. Every (experiment, seed) is its own process running the real command
line, ``python -m dylam_np.train soccer --weighting ... --seed S --total-steps N --quiet
--out DIR/<experiment>__<seed>``, at most ``--workers`` at a time, every experiment's seed 1
before any seed 2; with ``--backend ray`` each is a Ray task that runs the same command on
some node of a cluster (``backend_ray.py``). Rerunning the same command is safe: each run
directory's state (``runs.run_dir.run_state``) decides whether it is skipped, resumed, extended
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
import os
import sys
import time

import numpy as np

from ..runs.presets import PRESETS
from ..runs.errors import UsageError
from ..runs.options import ArgumentParser, nonblank, positive_int, report
from .sweeps import SWEEPS
from .measures import GOAL_WINDOW, mean_stderr, summarise_lunar_run, summarise_run
from ..runs.locking import DirLock, refuse_if_locked, refuse_shipped
from ..runs.run_dir import run_state
from .backend_local import (Job, Stop, duration_text, check_job, dry_run_job, make_jobs,  # noqa: F401
                     plan_job, remove_if_broken, run_job, run_jobs)

SWEEP_PRESETS = tuple(dict.fromkeys(p for s in SWEEPS.values() for p in s.presets))


MAX_SEED_COUNT = 100
"""The largest ``--seeds N``: a larger N is far more likely a seed than a count."""
MAX_SEEDS = 1000
"""The most seeds of one sweep, given as ``A-B`` or ``A,B,...``: checked before the list is
built (``1-100000000`` would take minutes and gigabytes to build, then start 10^8 runs)."""


def _too_many(text, n):
    return argparse.ArgumentTypeError(
        f"--seeds {text} is {n:,} seeds; at most {MAX_SEEDS:,} in one sweep (split the range "
        "into several sweeps over the same --out)")


def seed_list(text):
    """argparse type of ``--seeds``: ``N`` (seeds 1 to N, N <= ``MAX_SEED_COUNT``), ``A-B``
    (A to B) or ``A,B,...`` (at most ``MAX_SEEDS`` seeds), each seed an integer >= 0, none
    twice."""
    try:
        if "," in text:
            if text.count(",") >= MAX_SEEDS:
                raise _too_many(text if len(text) < 40 else text[:37] + "...", text.count(",") + 1)
            seeds = [int(t) for t in text.split(",")]
        elif "-" in text.strip()[1:]:
            lo, hi = (int(t) for t in text.split("-", 1))
            if hi - lo + 1 > MAX_SEEDS:
                raise _too_many(text, hi - lo + 1)
            seeds = list(range(lo, hi + 1))
        else:
            count = int(text)
            if count > MAX_SEED_COUNT:  # a seed meant as a count: 1001 would start 1,001 runs
                raise argparse.ArgumentTypeError(
                    f"--seeds {text} asks for the {count} seeds 1..{count}; for the one seed "
                    f"{count} write --seeds {count}-{count} (a count above {MAX_SEED_COUNT} is "
                    "refused: write A-B to mean it)")
            seeds = list(range(1, count + 1))
    except ValueError:
        seeds = []
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"expected N (seeds 1..N), A-B or A,B,... of distinct "
                                         f"integers >= 0, got {text!r}")
    return seeds


# --------------------------------------------------------------------------- summary

def _pm(mean, se, fmt="{:+.3f}"):
    if not np.isfinite(mean):
        return "n/a"
    return fmt.format(mean) + (" +- " + fmt.format(se).lstrip("+") if np.isfinite(se) else "")


#: What each kind of sweep reports per run (``Sweep.measure``): the function, then per column
#: its header and how the runs' values become a cell.
def _median_first(values):
    reached = [v for v in values if v is not None]
    median = np.median([v if v is not None else np.inf for v in values]) if values else np.nan
    return (f"{len(reached)}/{len(values)}, median "
            + ("never" if not np.isfinite(median) else f"{median:,.0f}"))


MEASURES = {
    "soccer": (summarise_run, [("goal score", "goal", None), ("Move return", "move", None)]),
    "lunar": (summarise_lunar_run, [("reached 200", "first", _median_first),
                                    ("final return", "final", "{:+.1f}"),
                                    ("landed", "landed", "{:.2f}")]),
}


def summary_table(jobs, window=GOAL_WINDOW, measure="soccer"):
    """Lines of the final table: per experiment, mean over seeds +- standard error. A run
    with a damaged file is left out of its row (its metrics) or of the finished count (its
    checkpoint), and a line after the table names the file and what is wrong."""
    summarise, columns = MEASURES[measure]
    by_exp = {}
    for job in jobs:
        by_exp.setdefault(job.experiment.name, []).append(job)
    width = 24 if measure == "lunar" else 20
    lines = [f"mean over seeds +- standard error; each seed: mean of its last {window} episodes",
             f"{'experiment':<15}{'finished':>9}{'episodes':>10}"
             + "".join(f"{h:>{width}}" for h, _, _ in columns)]
    damaged = []
    for name, exp_jobs in by_exp.items():
        rows, done = [], 0
        for j in exp_jobs:
            try:
                rows.append(summarise(j.run_dir, window))
                state = run_state(j.run_dir)
            except (OSError, ValueError, KeyError) as e:  # run_dir.DamagedRunFile among them
                damaged.append(f"{j.name:<15} left out: {e}")
                continue
            done += state[0] == "finished" and state[1] >= j.total_steps
        episodes = min((r["episodes"] for r in rows), default=0)
        cells = []
        for _, key, how in columns:
            values = [r[key] for r in rows]
            cells.append(how(values) if callable(how) else
                         _pm(*mean_stderr(values), **({"fmt": how} if how else {})))
        lines.append(f"{name:<15}{f'{done}/{len(exp_jobs)}':>9}{episodes:>10}"
                     + "".join(f"{c:>{width}}" for c in cells))
    return lines + damaged


# --------------------------------------------------------------------------- command line

def add_backend_options(p):
    """Where the runs go: processes here, or Ray tasks (``backend_ray.py``)."""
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
    Ray: Ray missing or no cluster at HOST:PORT (``experiments.backend_ray.check_address``). Starts and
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
    from .backend_ray import check_address  # here, so that the package never needs Ray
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
    from .backend_ray import RayBackend
    return RayBackend(args.address, args.cpus_per_run or 1, args.workers,
                      300.0 if args.sync_every is None else args.sync_every)


def build_parser():
    p = ArgumentParser(prog="python -m dylam_np.sweep", description=__doc__.split("\n")[0],
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", choices=sorted(SWEEPS), help="which sweep")
    p.add_argument("--seeds", type=seed_list, default=None, help="N (seeds 1..N), A-B or "
                   "A,B,...; default: the soccer sweeps 1-3, lunar-compare the report seeds "
                   "1001-1010 (docs/experiments.md)")
    p.add_argument("--preset", choices=SWEEP_PRESETS, default=None,
                   help="the train preset of the runs: for the soccer sweeps soccer (default; "
                        "this project's settings, 1M steps), soccer-table2 (Table 2's, 8M "
                        "steps), or soccer-vss / soccer-vss-table2 (the thesis's 3-against-3 "
                        "setting); for the Lunar Lander sweeps lunar (an arm may name its own)")
    p.add_argument("--total-steps", type=positive_int, default=None,
                   help="environment steps per run (default: the sweep's, else the preset's)")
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
    total = (args.total_steps or SWEEPS[args.sweep].total_steps
             or PRESETS[args.preset]["total_steps"])
    return total, make_jobs(experiments, args.seeds, out, total, args.preset,
                            args.checkpoint_every)


def _seeds(seeds):
    """``1-3`` or ``1001-1010`` for consecutive seeds, else ``1,4,9``."""
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))) and len(seeds) > 1:
        return f"seeds {seeds[0]}-{seeds[-1]}"
    return "seed" + "s" * (len(seeds) > 1) + " " + ",".join(map(str, seeds))


def dry_run(args, experiments, out, where):
    """``--dry-run``: the sweep's own checks without its lock (``refuse_if_locked``, the
    directory writable), then each run as ``dry_run_job`` finds it. Exit code 0, or 1 if a
    run would fail; UsageError if the sweep itself would be refused."""
    from ..runs.run_config import check_out_dir
    refuse_if_locked(out)
    check_out_dir(out)
    total, jobs = _jobs(args, experiments, out)
    print(f"dry run of sweep {args.sweep}: {len(experiments)} experiments x "
          f"{len(args.seeds)} seeds ({_seeds(args.seeds)}) = {len(jobs)} runs of {total:,} steps ({args.preset} preset), {where} -> "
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
        chosen = SWEEPS[args.sweep]
        experiments = list(chosen.experiments)
        args.seeds = args.seeds or list(chosen.seeds)
        args.preset = args.preset or chosen.presets[0]
        if args.preset not in chosen.presets:
            raise UsageError(f"--preset {args.preset} is not a preset of sweep {args.sweep} "
                             f"(its presets: {', '.join(chosen.presets)})")
        if args.only is not None:
            wanted = [n.strip() for n in args.only.split(",") if n.strip()]
            known = [e.name for e in experiments]
            unknown = [n for n in wanted if n not in known]
            if unknown or not wanted:
                raise UsageError(f"--only: unknown experiment(s) "
                                 f"{', '.join(unknown) or '(none given)'} of sweep "
                                 f"{args.sweep} (known: {', '.join(known)})")
            experiments = [e for e in experiments if e.name in wanted]
        default_out = chosen.out + ("" if args.preset == chosen.presets[0] else
                                    "_" + args.preset.split("-", 1)[-1].replace("-", "_"))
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
        print(f"sweep {args.sweep}: {len(experiments)} experiments x {len(args.seeds)} seeds "
              f"({_seeds(args.seeds)}) = "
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
    print(f"\n{len(jobs)} runs in {duration_text(time.perf_counter() - t0)}: "
          + ", ".join(f"{n} {s}" for s, n in counts.items())
          + (f"; {retries} {'retry' if retries == 1 else 'retries'} after a lost node"
             if retries else ""))
    print("\n".join(summary_table(jobs, measure=SWEEPS[args.sweep].measure)))
    if interrupted:
        print(f"{parser.prog}: interrupted: rerun the same command to resume", file=sys.stderr)
        return 130
    if counts.get("failed"):
        failed = [r["name"] for r in results if r["status"] == "failed"]
        print(f"{parser.prog}: error: {len(failed)} of {len(jobs)} runs failed "
              f"({', '.join(failed)}); their lines above say why", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
