"""DyLam with hand-set ranges against ``--ranges auto``, on the same seeds, on two tasks.

    python studies/auto_ranges.py                     # 3 seeds, 1M steps, 1 run at a time
    python studies/auto_ranges.py --seeds 1 2 3 4 5 --workers 2

* LunarLanderStrat (this project): the thesis's ranges (Section 5.1.2) against auto.
* ``mo-lunar-lander-v3`` from MO-Gymnasium (``pip install -r requirements-mo.txt``), a
  vector-reward environment written by another project: landing +-100, shaping, main-engine
  fuel, side-engine fuel. It declares no DyLam ranges; the hand-set ones below are a
  designer's reading of its reward definition (the terminal reward is +-100; the shaping
  return runs from about -100 for a crash far away to about +150 for a landing from the
  start; each fuel component is -0.5 to -1 per firing step, unscaled (the scalar reward
  weights them 0.3 and 0.03), and -100 is about what Gymnasium's scripted lander spends on
  the main engine in an episode, -96 on average; a longer flight spends more, and its
  inverse score is clipped at 1: ``studies/mo_lunar_heuristic.py``).

Each run is the real command line in its own process and run directory (finished runs are
reused). Prints, per arm and seed, the step at which the 100-episode mean of Gymnasium's own
Lunar Lander return (both environments pass it in ``info["original_reward"]``) first
reaches 200, its peak and final value, and the final landing rate where there is one.
"""
import argparse
import os
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ppo_lunar import ROOT, run_cli, seed_row, summarise  # noqa: E402

# tau 0.995 as lunar-thesis has it (and as --env defaulted to when these runs were made)
MO_ENV = ["--env", "mo_gymnasium:mo-lunar-lander-v3", "--tau", "0.995"]
ARMS = {
    "lunar/thesis": ["lunar-thesis"],
    "lunar/auto": ["lunar-thesis", "--ranges", "auto"],
    "mo-lunar/hand": MO_ENV + ["--ranges=-100:100,-100:150,-100:0,-100:0"],
    "mo-lunar/auto": MO_ENV + ["--ranges", "auto"],
}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--total-steps", type=int, default=1_000_000)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS))
    p.add_argument("--out", default=os.path.join(ROOT, "runs", "bench_auto_ranges"))
    args = p.parse_args()
    if any(a.startswith("mo-") for a in args.arms):
        try:
            import mo_gymnasium  # noqa: F401
        except ImportError:
            sys.exit("studies/auto_ranges.py: MO-Gymnasium is not installed: "
                     "pip install -r requirements-mo.txt (or --arms lunar/thesis lunar/auto)")
    jobs = [(os.path.join(args.out, f"{a.replace('/', '_')}__{s}"), ARMS[a], s)
            for a in args.arms for s in args.seeds]
    with ThreadPoolExecutor(args.workers) as pool:
        list(pool.map(lambda j: run_cli(*j, args.total_steps), jobs))
    rows = {a: [(s, summarise(os.path.join(args.out, f"{a.replace('/', '_')}__{s}")))
                for s in args.seeds] for a in args.arms}
    print("\n".join(table_lines(args.total_steps, rows)))


def table_lines(total_steps, rows):
    """The benchmark's table: ``rows`` is ``{arm: [(seed, ppo_lunar.summarise's row)]}``."""
    lines = [f"PPO + DyLam, {total_steps:,} steps per run, 100-episode means of the return",
             f"{'arm':<15}{'seed':>5}{'first >= 200':>14}{'peak':>9}{'final':>9}{'success':>9}"]
    for a, seeded in rows.items():
        lines += [seed_row(a, s, r, name_width=15, landed_width=9) for s, r in seeded]
        got = [r for _, r in seeded]
        reached = sum(r["first_200"] is not None for r in got)
        lines.append(f"{a:<15}{'med':>5}{'':>14}{np.median([r['peak_return'] for r in got]):9.1f}"
                     f"{np.median([r['final_return'] for r in got]):9.1f}"
                     f"   reached 200 in {reached}/{len(got)} seeds")
    return lines


if __name__ == "__main__":
    main()
