"""DDPG + DyLam against Balanced static weights on VSSStrat: the thesis's Fig. 13, measured.

    python benchmarks/ddpg_soccer.py                     # DyLam, Balanced, Move_null; 3 seeds
    python benchmarks/ddpg_soccer.py --no-with-move-null --seeds 1 2 --total-steps 300000

Runs DyLam (the soccer preset, tau 0), Balanced (Table 1's 0.25 each) and, unless
``--no-with-move-null``, Move_null (Table 1: no Move component; Fig. 8 says it learns
nothing), each for the same ``--total-steps`` and seeds, ``--workers`` at a time. Each run
is the real command line in its own process and run directory ``OUT/<experiment>__<seed>``,
managed by the sweep's runner (``dylam_np.sweep``; ``--backend ray [--address HOST:PORT]``
runs them as Ray tasks, as the sweep does): finished runs are skipped, interrupted ones
resumed, so rerunning only reprints and redraws. The default budget, 1M steps (the ``soccer``
preset's), takes about 12 minutes per run on the 2-core reference machine with two runs at
a time (1,300-1,500 environment steps and 320-370 gradient updates per second each), inside
issue 5's limit of 30 minutes per run; the whole benchmark about an hour.

Prints per run:

* the **goal score**: the mean Goal component over the last 100 episodes (the mean of
  ``return_Goal``, which is the ``goal`` column: +1 scored, -1 conceded; checked equal), and
  the Move return over the same episodes;
* **steps/s** and **updates/s**: environment steps made, and gradient steps (the sum of
  ``losses.csv``'s ``updates`` column), divided by the run's wall time. The wall time is
  measured by the parent around each child process (``time.perf_counter`` from launch to
  exit, so interpreter start-up, the warm-up, checkpoints and the final plots are in it) and
  summed over the processes that built the run (a resumed run adds its pieces); the CPU
  time next to it (user + system of that child) shows how much of the wall time the run had
  a core for: CPU/wall well below 1 means the machine was busy with other work;
* **peak RSS**: the child's peak resident memory, ``ru_maxrss`` of the resource usage that
  ``os.wait4`` returns for that one child (the largest over its processes if resumed).
  ``resource.getrusage(RUSAGE_CHILDREN)`` would be wrong here: with concurrent children it
  reports the largest of all of them.

These come from ``invocations.jsonl`` in each run directory (``dylam_np.sweep``), so they
survive a rerun; a run made some other way shows n/a. Then the target checks: DyLam's goal
score >= 0.5 per seed, DyLam's mean within 0.1 of Balanced's (at most 0.1 below it), and
Move_null's goal score, and the figures ``ddpg_soccer.png`` (Balanced vs DyLam goal score,
Fig. 13), ``ddpg_soccer_weights.png`` (Fig. 14) and ``ddpg_soccer_move_null.png``.
"""
import argparse
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from dylam_np.experiments.sweeps import SWEEPS  # noqa: E402
from dylam_np.experiments.measures import GOAL_WINDOW
from dylam_np.figures.curves import plot_groups, plot_weights_mean  # noqa: E402
from dylam_np.runs.run_dir import load_csv, read_invocations, run_state  # noqa: E402
from dylam_np.runs.errors import UsageError  # noqa: E402
from dylam_np.runs.options import report
from dylam_np.experiments.measures import mean_stderr  # noqa: E402
from dylam_np.experiments.sweep import add_backend_options, make_jobs, open_backend  # noqa: E402

EXPERIMENTS = {e.name: e for e in SWEEPS["soccer-grid"]}


def measure(run_dir, window=GOAL_WINDOW):
    """Goal score, Move return, steps and the timings of one run directory."""
    out = {"goal": np.nan, "move": np.nan, "goal_column": np.nan, "episodes": 0}
    path = os.path.join(run_dir, "metrics.csv")
    if os.path.isfile(path):
        m = load_csv(path)
        last = slice(max(0, m["step"].size - window), m["step"].size)
        if m["step"].size:
            out.update(goal=float(np.mean(m["return_Goal"][last])),
                       goal_column=float(np.mean(m["goal"][last])),
                       move=float(np.mean(m["return_Move"][last])), episodes=m["step"].size)
    try:
        out["steps"] = run_state(run_dir)[1] or 0
    except (OSError, ValueError, KeyError):
        out["steps"] = 0
    losses_path = os.path.join(run_dir, "losses.csv")
    out["updates"] = (int(np.nansum(load_csv(losses_path)["updates"]))
                      if os.path.isfile(losses_path) else 0)
    calls = [c for c in read_invocations(run_dir) if c.get("end_step") is not None]
    if calls:
        out["wall_s"] = sum(c["wall_s"] for c in calls)
        out["cpu_s"] = sum(c["cpu_s"] for c in calls)
        out["made"] = sum(c["end_step"] - c["start_step"] for c in calls)
        out["rss_mb"] = max(c["max_rss_kb"] for c in calls) / 1024
    return out


def _f(x, fmt, unit="", width=0):
    """``x`` formatted with ``unit``, or n/a, right-aligned in ``width``."""
    text = format(x, fmt) + unit if x is not None and np.isfinite(x) else "n/a"
    return text.rjust(width)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--total-steps", type=int, default=1_000_000,
                   help="environment steps per run (default 1M: about 12 min per run)")
    p.add_argument("--with-move-null", action=argparse.BooleanOptionalAction, default=True,
                   help="also run Move_null (default on)")
    p.add_argument("--out", default=os.path.join(ROOT, "runs", "bench_ddpg_soccer"))
    add_backend_options(p)  # --workers, --backend ray, --address, ... as the sweep has them
    args = p.parse_args()
    if args.total_steps < 1 or min(args.seeds) < 0:
        p.error("--total-steps must be >= 1, seeds >= 0")
    try:
        backend = open_backend(args)
    except UsageError as e:
        sys.exit(report(p.prog, e))
    names = ["DyLam", "Balanced"] + (["Move_null"] if args.with_move_null else [])
    jobs = make_jobs([EXPERIMENTS[n] for n in names], args.seeds, args.out, args.total_steps)
    print(f"{len(jobs)} runs of {args.total_steps:,} steps, {backend.where}, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} -> {args.out}",
          flush=True)
    try:
        _, interrupted = backend.run(jobs)
    finally:
        backend.close()

    print(f"\nVSSStrat, DDPG, {args.total_steps:,} steps per run; goal score and Move return: "
          f"means over the last {GOAL_WINDOW} episodes; rates per second of wall time")
    print(f"{'experiment':<11}{'seed':>5}{'steps':>11}{'goal':>8}{'Move':>8}{'wall':>9}"
          f"{'CPU/wall':>9}{'steps/s':>9}{'updates/s':>10}{'peak RSS':>10}")
    results = {}
    for job in sorted(jobs, key=lambda j: (names.index(j.experiment.name), j.seed)):
        r = measure(job.run_dir)
        results.setdefault(job.experiment.name, []).append(r)
        if r["episodes"] and abs(r["goal"] - r["goal_column"]) > 1e-9:
            print(f"warning: {job.name}: mean return_Goal {r['goal']} differs from the mean "
                  f"goal column {r['goal_column']}")
        wall = r.get("wall_s")
        per_s = (lambda x: x / wall) if wall else (lambda x: None)  # noqa: E731
        print(f"{job.experiment.name:<11}{job.seed:>5}{r['steps']:>11,}"
              f"{_f(r['goal'], '.3f', width=8)}{_f(r['move'], '.3f', width=8)}"
              f"{_f(wall and wall / 60, '.1f', 'm', 9)}{_f(per_s(r.get('cpu_s')), '.2f', width=9)}"
              f"{_f(per_s(r.get('made')), ',.0f', width=9)}"
              f"{_f(per_s(r['updates']), ',.1f', width=10)}"
              f"{_f(r.get('rss_mb'), ',.0f', ' MB', 10)}")
    print()
    for name, rows in results.items():
        g, gse = mean_stderr([r["goal"] for r in rows])
        m, mse = mean_stderr([r["move"] for r in rows])
        rates = [r["made"] / r["wall_s"] for r in rows if r.get("wall_s")]
        print(f"{name:<11} goal score {_f(g, '.3f')} +- {_f(gse, '.3f')}, Move return "
              f"{_f(m, '.3f')} +- {_f(mse, '.3f')} (mean +- s.e. over {len(rows)} seeds)"
              + (f", {np.mean(rates):,.0f} steps/s" if rates else ""))

    dylam = [r["goal"] for r in results["DyLam"]]
    hits = sum(bool(np.isfinite(x) and x >= 0.5) for x in dylam)
    print(f"\nDyLam goal score >= 0.5 in {hits}/{len(dylam)} seeds "
          f"({', '.join(_f(x, '.3f') for x in dylam)})")
    d_mean, b_mean = mean_stderr(dylam)[0], mean_stderr([r["goal"] for r in results["Balanced"]])[0]
    within = np.isfinite(d_mean) and np.isfinite(b_mean) and d_mean >= b_mean - 0.1
    print(f"DyLam within 0.1 of Balanced (DyLam mean >= Balanced mean - 0.1): "
          f"{'yes' if within else 'no'} (means DyLam {_f(d_mean, '.3f')}, Balanced "
          f"{_f(b_mean, '.3f')}, difference {_f(d_mean - b_mean, '+.3f')})")
    if "Move_null" in results:
        null = [r["goal"] for r in results["Move_null"]]
        low = sum(bool(np.isfinite(x) and x < 0.1) for x in null)
        print(f"Move_null goal score {_f(mean_stderr(null)[0], '.3f')} "
              f"({', '.join(_f(x, '.3f') for x in null)}); below 0.1 in {low}/{len(null)} seeds "
              "(Fig. 8: without Move the agent learns nothing)")

    groups = {n: [j.run_dir for j in jobs if j.experiment.name == n and
                  measure(j.run_dir)["episodes"]] for n in names}
    if groups["DyLam"] or groups["Balanced"]:
        fig = plot_groups({n: groups[n] for n in ("Balanced", "DyLam") if groups[n]}, "goal",
                          os.path.join(args.out, "ddpg_soccer.png"),
                          f"goal score (mean of last {GOAL_WINDOW} episodes)",
                          title="VSSStrat: DDPG + DyLam vs Balanced (mean +- s.e. over seeds)")
        print(f"figure: {fig}")
        if groups.get("Move_null"):
            print("figure: " + plot_groups(
                {n: groups[n] for n in ("Balanced", "Move_null") if groups[n]}, "goal",
                os.path.join(args.out, "ddpg_soccer_move_null.png"),
                f"goal score (mean of last {GOAL_WINDOW} episodes)",
                title="VSSStrat: Balanced vs Move_null (mean +- s.e. over seeds)"))
        weights = plot_weights_mean([j.run_dir for j in jobs if j.experiment.name == "DyLam"],
                                    os.path.join(args.out, "ddpg_soccer_weights.png"),
                                    "VSSStrat: DyLam weights (mean +- s.e. over seeds)")
        if weights:
            print(f"figure: {weights}")
    else:
        print("no episodes yet: no figures")
    return 130 if interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
