"""PPO + DyLam against plain PPO on LunarLanderStrat: the thesis's Fig. 15, measured.

    python benchmarks/ppo_lunar.py                 # 3 seeds each, 1M steps, 2 at a time
    python benchmarks/ppo_lunar.py --seeds 1 2 --total-steps 500000 --workers 1
    python benchmarks/ppo_lunar.py --preset lunar --seeds 1 2 3 4 5 --out runs/bench_lunar_default

``--preset lunar-thesis`` (the default here) is Table 3 and the thesis's DyLam as printed, the
configuration of the thesis's Fig. 15; ``--preset lunar`` is the main job's (docs/results.md).

Each run is the real command line (``python -m dylam_np.train lunar --weighting ...``) in
its own process and run directory; finished runs are reused, so rerunning only redraws.
Prints, per seed, the step at which the 100-episode mean original return first reaches
200, the final 100-episode mean return and landing rate, then the medians, and draws the
mean curves with standard-error bands (``ppo_lunar.png``, ``ppo_lunar_landed.png``) and
the mean DyLam weights (``ppo_lunar_weights.png``) in the output directory.
"""
import argparse
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from dylam_np.figures.curves import plot_groups, plot_weights_mean  # noqa: E402
from dylam_np.runs.run_dir import load_csv  # noqa: E402
from dylam_np.experiments.measures import episode_facts  # noqa: E402


def run_cli(out_dir, argv, seed, total_steps):
    """``python -m dylam_np.train ARGV --seed S --total-steps N`` into ``out_dir``; a
    finished run is reused, an interrupted one resumed."""
    if os.path.exists(os.path.join(out_dir, "return.png")):
        return out_dir
    cmd = [sys.executable, "-m", "dylam_np.train", *argv, "--seed", str(seed),
           "--total-steps", str(total_steps), "--quiet"]
    if os.path.exists(os.path.join(out_dir, "checkpoint.npz")):
        cmd = [sys.executable, "-m", "dylam_np.train", "--resume", out_dir, "--total-steps",
               str(total_steps), "--quiet"]
    else:
        cmd += ["--out", out_dir]
    subprocess.run(cmd, cwd=ROOT, check=True)
    return out_dir


def run_one(out_dir, weighting, seed, total_steps, extra, preset="lunar-thesis"):
    return run_cli(out_dir, [preset, "--weighting", weighting, *extra], seed, total_steps)


def summarise(run_dir, target=200.0, window=100):
    """First step at which the 100-episode mean return reaches ``target``, its peak and final
    value (the original return, or the sum of the components), and the final success rate
    (``experiments.measures.episode_facts``, what ``facts.json`` ships)."""
    return from_facts(episode_facts(load_csv(os.path.join(run_dir, "metrics.csv")), window,
                                    (target,)), target)


def from_facts(f, target=200.0):
    """``summarise``'s row from a run's facts (``episode_facts``, or a shipped
    ``facts.json``), so a table prints the same from the runs and from docs/data."""
    return {"first_200": f["first_reach"][f"{target:g}"], "final_return": f["final_return"],
            "final_landed": f.get("final_success", float("nan")),
            "peak_return": f["peak_return"]}


def seed_row(name, seed, r, name_width=10, landed_width=8):
    """One seed's row of the benchmarks' tables: first step at 200, peak, final, landed."""
    first = f"{r['first_200']:,}" if r["first_200"] is not None else "never"
    return (f"{name:<{name_width}}{seed:>5}{first:>14}{r['peak_return']:9.1f}"
            f"{r['final_return']:9.1f}{r['final_landed']:{landed_width}.2f}")


def table_lines(preset, total_steps, rows):
    """The benchmark's table: ``rows`` is ``{weighting: [(seed, summarise's row), ...]}``."""
    lines = [f"LunarLanderStrat, PPO ({preset}), {total_steps:,} steps per run, "
             "100-episode means of the original return",
             f"{'weighting':<10}{'seed':>5}{'first >= 200':>14}{'peak':>9}{'final':>9}"
             f"{'landed':>8}"]
    for w, seeded in rows.items():
        lines += [seed_row(w, s, r) for s, r in seeded]
        got = [r for _, r in seeded]
        firsts = [r["first_200"] for r in got]
        reached = [f for f in firsts if f is not None]
        med_first = (f"{int(np.median([f if f is not None else np.inf for f in firsts])):,}"
                     if len(reached) * 2 > len(firsts) else "never")
        lines.append(f"{w:<10}{'med':>5}{med_first:>14}"
                     f"{np.median([r['peak_return'] for r in got]):9.1f}"
                     f"{np.median([r['final_return'] for r in got]):9.1f}"
                     f"{np.median([r['final_landed'] for r in got]):8.2f}"
                     f"   reached 200 in {len(reached)}/{len(firsts)} seeds")
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--total-steps", type=int, default=1_000_000)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--weightings", nargs="+", default=["dylam", "scalar"])
    p.add_argument("--out", default=os.path.join(ROOT, "runs", "bench_ppo_lunar"))
    p.add_argument("--extra", default="", help="more train options, e.g. '--adv-norm joint'")
    p.add_argument("--preset", default="lunar-thesis", choices=("lunar-thesis", "lunar"),
                   help="the thesis's configuration (default) or the main job's")
    args = p.parse_args()
    extra = args.extra.split()
    jobs = [(os.path.join(args.out, f"{w}__{s}"), w, s) for w in args.weightings for s in args.seeds]
    with ThreadPoolExecutor(args.workers) as pool:
        list(pool.map(lambda j: run_one(*j, args.total_steps, extra, args.preset), jobs))

    groups = {w: [os.path.join(args.out, f"{w}__{s}") for s in args.seeds]
              for w in args.weightings}
    rows = {w: [(s, summarise(d)) for s, d in zip(args.seeds, dirs)] for w, dirs in groups.items()}
    print("\n".join(table_lines(args.preset, args.total_steps, rows)))
    fig = plot_groups(groups, "original_return", os.path.join(args.out, "ppo_lunar.png"),
                      "original return (mean of last 100 episodes)", hline=200,
                      title="LunarLanderStrat: PPO + DyLam vs PPO (mean +- s.e. over seeds)")
    plot_groups(groups, "landed", os.path.join(args.out, "ppo_lunar_landed.png"),
                "landing rate (mean of last 100 episodes)")
    if "dylam" in groups:
        plot_weights_mean(groups["dylam"], os.path.join(args.out, "ppo_lunar_weights.png"),
                          "LunarLanderStrat: DyLam weights (mean +- s.e. over seeds)")
    print(f"figures: {fig} (and _landed, _weights)")


if __name__ == "__main__":
    main()
