"""Figs. 17 and 19 of the thesis, measured: DyLam's mean weights as static weights, and DyLam
without smoothing, each against DyLam on LunarLanderStrat (PPO, the thesis's settings).

    python benchmarks/ppo_lunar_ablations.py              # 3 seeds, 1M steps, 1 run at a time
    python benchmarks/ppo_lunar_ablations.py --seeds 1 2 3 --workers 2

* DyLam: ``python -m dylam_np.train lunar-thesis`` (the runs of ``benchmarks/ppo_lunar.py``, reused
  from the same output directory when they are there).
* Fig. 17, ``static_mean``: ``--weighting static --weights W``, W the mean of every row of
  every DyLam run's ``weights.csv`` (over time, then over seeds), computed here from the
  files. The thesis reports that this agent earns more reward yet lands less often than
  DyLam; so both the original return and the landing rate are printed.
* Fig. 19, ``tau0``: ``--tau 0``, no smoothing of Eq. 4.5, against DyLam's 0.995: (a) the
  return, (b) the policy loss (``losses.csv``'s ``policy_loss``, one row per iteration), its
  variance over the run and within windows of 50 iterations.

Every run is the real command line in its own process; finished runs are reused. Figures
(mean +- s.e. over seeds): ``fig17_return.png``, ``fig17_landed.png``, ``fig19a_return.png``,
``fig19b_policy_loss.png`` in the output directory.
"""
import argparse
import os
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ppo_lunar import ROOT, run_cli, summarise  # noqa: E402

from dylam_np.figures.curves import mean_and_stderr, plot_groups  # noqa: E402
from dylam_np.runs.run_dir import WEIGHTS, load_csv  # noqa: E402
from dylam_np.figures.thesis import plot_policy_loss  # noqa: E402
from dylam_np.experiments.measures import policy_loss_variance


def mean_weights(dirs):
    """The mean lambda over every row of each run's weights.csv, then over the runs."""
    per_run = []
    for d in dirs:
        w = load_csv(os.path.join(d, WEIGHTS))
        per_run.append([w[k].mean() for k in w if k.startswith("lambda_")])
    return np.mean(per_run, axis=0)


def table_lines(total_steps, seeds, weights, rows, variances, loss_window=50):
    """The benchmark's printout: ``rows`` ``{arm: [ppo_lunar.summarise's row per seed]}``,
    ``variances`` ``{arm: [(whole run, windows) per seed]}`` of DyLam and DyLam tau=0 (the
    policy loss's, ``experiments.measures.policy_loss_variance``; ``facts.json`` ships them)."""
    lines = [f"LunarLanderStrat, PPO, {total_steps:,} steps per run, seeds {list(seeds)}",
             f"static_mean weights (mean of DyLam's weights.csv rows, then seeds): [{weights}]",
             f"{'arm':<12}{'first >= 200':>14}{'peak':>9}{'final return':>17}"
             f"{'final landed':>15}"]
    for name, got in rows.items():
        final = mean_and_stderr([[r["final_return"]] for r in got])
        landed = mean_and_stderr([[r["final_landed"]] for r in got])
        reached = sum(r["first_200"] is not None for r in got)
        lines.append(f"{name:<12}{f'{reached}/{len(got)} seeds':>14}"
                     f"{np.mean([r['peak_return'] for r in got]):9.1f}"
                     f"{f'{final[0][0]:.1f} +- {final[1][0]:.1f}':>17}"
                     f"{f'{landed[0][0]:.2f} +- {landed[1][0]:.2f}':>15}")
    v = {name: np.asarray(x, dtype=np.float64).reshape(-1, 2) for name, x in variances.items()}
    for name in ("DyLam", "DyLam tau=0"):
        lines.append(f"policy loss variance, {name:<12} whole run {np.mean(v[name][:, 0]):.3g}, "
                     f"{loss_window}-iteration windows {np.mean(v[name][:, 1]):.3g} "
                     "(mean over seeds)")
    a, b = v["DyLam tau=0"].mean(axis=0), v["DyLam"].mean(axis=0)
    lines.append(f"smoothing (0.995 vs 0) changes the policy-loss standard deviation by "
                 f"{100 * (np.sqrt(b[0] / a[0]) - 1):+.0f}% (whole run), "
                 f"{100 * (np.sqrt(b[1] / a[1]) - 1):+.0f}% (windows)")
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--total-steps", type=int, default=1_000_000)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--out", default=os.path.join(ROOT, "runs", "bench_ppo_lunar"))
    p.add_argument("--loss-window", type=int, default=50)
    args = p.parse_args()
    run = lambda name, argv: [run_cli(os.path.join(args.out, f"{name}__{s}"), argv, s,  # noqa: E731
                                      args.total_steps) for s in args.seeds]
    with ThreadPoolExecutor(args.workers) as pool:  # DyLam first: static_mean needs it
        dylam = [f.result() for f in [pool.submit(run_cli, os.path.join(args.out, f"dylam__{s}"),
                                                  ["lunar-thesis", "--weighting", "dylam"], s,
                                                  args.total_steps) for s in args.seeds]]
        w = mean_weights(dylam)
        weights = ",".join(f"{x:.6f}" for x in w)
        jobs = [pool.submit(run, "static_mean", ["lunar-thesis", "--weighting", "static",
                                                 "--weights", weights]),
                pool.submit(run, "tau0", ["lunar-thesis", "--tau", "0"])]
        static, tau0 = (j.result() for j in jobs)
    groups = {"DyLam": dylam, "static_mean": static, "DyLam tau=0": tau0}
    rows = {name: [summarise(d) for d in dirs] for name, dirs in groups.items()}
    variances = {name: policy_loss_variance(groups[name], args.loss_window)
                 for name in ("DyLam", "DyLam tau=0")}
    print("\n".join(table_lines(args.total_steps, args.seeds, weights, rows, variances,
                                args.loss_window)))
    out = args.out
    plot_groups({"DyLam": dylam, "static_mean": static}, "original_return",
                os.path.join(out, "fig17_return.png"), "original return (mean of last 100)",
                hline=200, title="Fig. 17: DyLam's mean weights as static weights")
    plot_groups({"DyLam": dylam, "static_mean": static}, "landed",
                os.path.join(out, "fig17_landed.png"), "landing rate (mean of last 100)",
                title="Fig. 17: landing rate")
    plot_groups({"DyLam tau=0.995": dylam, "DyLam tau=0": tau0}, "original_return",
                os.path.join(out, "fig19a_return.png"), "original return (mean of last 100)",
                hline=200, title="Fig. 19a: DyLam with and without smoothing")
    plot_policy_loss({"DyLam tau=0.995": dylam, "DyLam tau=0": tau0},
                     os.path.join(out, "fig19b_policy_loss.png"), args.loss_window,
                     title="Fig. 19b: PPO policy loss with and without smoothing of lambda",
                     loss="policy loss, Eq. (4.13)")
    print(f"figures in {out}: fig17_return.png, fig17_landed.png, fig19a_return.png, "
          "fig19b_policy_loss.png")


if __name__ == "__main__":
    main()
