"""The figures of Chapter 5, drawn from run directories: ``python -m dylam_np.thesis_figures``.

Examples::

    python -m dylam_np.thesis_figures runs/sweep_soccer_grid   # -> runs/sweep_soccer_grid/figures
    python -m dylam_np.thesis_figures runs/sweep_soccer_grid runs/sweep_soccer_tau --out figures

Reads the run directories ``SWEEP_DIR/<experiment>__<seed>`` that exist (several SWEEP_DIRs
are merged) and draws every figure they allow, each curve the mean over seeds with the
standard error shaded: Figs. 8-14 and 18 (the catalogue, with what each file shows, is in
``docs/experiments.md``). Prints the path of each figure written, a line for each one
skipped, and for Fig. 18b the policy-loss variance with and without smoothing.

Before anything is drawn, every run of an experiment a figure draws is checked
(``check_runs``): its files must be readable, and its ``config.json`` must be a soccer run
(``dylam/VSSStrat-v0``) of that experiment (``Experiment.conflicts_with``: weighting,
weights, tau, the seed of its name), with the hyperparameters of the experiment's other
seeds, and no seed may come twice (two copies of one run are not two seeds). A summary
(``docs/data``: already smoothed) is not a run. Anything else is one line naming the runs,
exit code 2, and nothing is written.
"""
import os
import re
import sys

import numpy as np

from ..runs.presets import PRESETS
from ..runs.errors import UsageError
from ..runs.options import ArgumentParser, nonblank, report
from ..experiments.sweeps import SWEEPS
from ..experiments.arms import COMPONENTS
from ..experiments.measures import GOAL_WINDOW, actor_loss_series, policy_loss_variance
from ..runs.locking import DirLock, refuse_shipped
from .curves import mean_and_stderr, plot_components, plot_groups, plot_weights_mean
from ..runs.smoothing import on_grid, rolling_std_on_grid
from ..runs.run_plots import check_backend, finish
from ..runs.run_dir import (CONFIG, METRICS, NotARunDirectory, is_summary, read_config, read_table, read_tables)

RUN_DIR = re.compile(r"^(?P<experiment>.+)__(?P<seed>\d+)$")
GOAL_LABEL = f"goal score (mean of last {GOAL_WINDOW} episodes)"
#: Every experiment a figure draws, by name (the sweeps' experiments).
EXPERIMENTS = {e.name: e for experiments in SWEEPS.values() for e in experiments}
SOCCER_ENV = PRESETS["soccer"]["env"]
#: Fig. 18's smoothed arms: Table 2's tau, and Table 2's rescaled to the run (docs/experiments.md).
SMOOTHED = ("DyLam_smooth", "DyLam_smooth_scaled")


def discover(sweep_dirs):
    """``{experiment: [run dirs, by seed]}`` of the run directories in ``sweep_dirs``."""
    runs = {}
    for sweep_dir in sweep_dirs:
        for name in sorted(os.listdir(sweep_dir)):
            m = RUN_DIR.match(name)
            path = os.path.join(sweep_dir, name)
            if m and os.path.isfile(os.path.join(path, CONFIG)):
                runs.setdefault(m["experiment"], []).append((int(m["seed"]), path))
    return {e: [p for _, p in sorted(v)] for e, v in runs.items()}


def _why_not(experiment, run_dir, config, first):
    """Why the run ``run_dir`` (its ``config``) is not a seed of ``experiment`` beside the
    experiment's ``first`` run (``(dir, config)`` or None), or None."""
    if is_summary(config):
        return "a summary, already smoothed; notebooks/ch5 draws docs/data with window=1"
    if config["env"] != SOCCER_ENV:
        return f"env {config['env']!r}, expected {SOCCER_ENV!r}"
    seed = int(RUN_DIR.match(os.path.basename(run_dir))["seed"])
    try:
        why = experiment.conflicts_with(config, seed)
    except ValueError:  # weights of another length than the experiment's
        why = f"weights {config.get('weights')}, expected {list(experiment.weights)}"
    if why or first is None:
        return why
    theirs, ours = first[1].get("algo_config") or {}, config.get("algo_config") or {}
    differ = sorted(k for k in {*theirs, *ours} if theirs.get(k) != ours.get(k))
    return f"{', '.join(differ[:3])} not those of {first[0]}" if differ else None


def check_runs(runs):
    """``UsageError`` (one line, naming them) unless every run of an experiment a figure
    draws is readable, a soccer run of that experiment, of one seed each (see the module
    docstring). Unknown experiments are left alone: no figure draws them."""
    problems = []
    for name, dirs in runs.items():
        experiment, first, seeds = EXPERIMENTS.get(name), None, {}
        if experiment is None:
            continue
        for d in dirs:
            try:
                config = read_config(d, ("env", "weighting", "seed"))
                read_tables(d, config)
            except NotARunDirectory as e:  # a DamagedRunFile: the file says what is wrong
                raise UsageError(str(e))
            seed = config["seed"]
            why = _why_not(experiment, os.path.normpath(d), config, first)
            if why is None and seed in seeds:
                same = os.path.realpath(d) == os.path.realpath(seeds[seed])
                why = (f"seed {seed} again, as {seeds[seed]}"
                       + (", the same directory" if same else "") + ": one seed is not two")
            if why:
                problems.append(f"{d} ({why})")
            else:
                first = first or (d, config)
                seeds[seed] = d
    if problems:
        more = f"; and {len(problems) - 5} more" if len(problems) > 5 else ""
        raise UsageError(f"{len(problems)} run(s) that no figure draws: "
                         + "; ".join(problems[:5]) + more)


def with_rows(dirs, source):
    """The run directories whose ``source`` CSV has at least one row."""
    out = []
    for d in dirs:
        table = read_table(d, source)
        if table is not None and table["step"].size:
            out.append(d)
    return out


def plot_policy_loss(groups, out_path, window, grid_points=200,
                     title="Fig. 18b: DDPG policy loss with and without smoothing of lambda",
                     loss="actor loss, Eq. (4.11)"):
    """Figs. 18b and 19b: the policy loss (left) and its rolling standard deviation over
    ``window`` iterations (right) of each group, mean over seeds with the standard error
    shaded. ``loss`` names it on the axes (PPO's is the clipped surrogate, Eq. 4.13).
    Returns ``out_path``, or the figure if it is None (``runs.run_plots.finish``)."""
    from matplotlib.figure import Figure  # here: main checks MPLBACKEND first
    fig = Figure(figsize=(11, 4))  # off-screen, without pyplot's global state
    axes = fig.subplots(1, 2, sharex=True)
    for label, dirs in groups.items():
        series = [actor_loss_series(d) for d in dirs]
        series = [(s, y) for s, y in series if y.size >= max(window, 2)]
        if not series:
            continue
        top = min(s[-1] for s, _ in series)
        bottom = max(s[0] for s, _ in series)
        grid = np.linspace(bottom, top, grid_points)
        for ax, curves in (
                (axes[0], [on_grid(s, y, grid) for s, y in series]),
                # the window's deviation is drawn at the window's last step
                (axes[1], [rolling_std_on_grid(s, y, grid, window) for s, y in series])):
            mean, se = mean_and_stderr(curves)
            ax.plot(grid, mean, label=f"{label} (n={len(series)})")
            ax.fill_between(grid, mean - se, mean + se, alpha=0.25)
    axes[0].set_ylabel(f"{loss} (mean of an iteration)")
    axes[1].set_ylabel(f"rolling std of the {loss.split(',')[0]} ({window} iterations)")
    for ax in axes:
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{title} (mean +- s.e. over seeds)", fontsize=9)
    return finish(fig, out_path)


def _goal_figures():
    """``(file, reference, experiments, column, ylabel, title)`` of Figs. 8-13: a figure is
    drawn if at least one of its experiments has episodes (the reference alone is not it)."""
    figures = []
    for number, comp in zip((8, 9, 10, 12), COMPONENTS):
        names = [f"{comp}_{k}" for k in ("double", "half", "null")]
        figures.append((f"fig{number:02d}_{comp.lower()}.png", "Balanced", names, "goal",
                        GOAL_LABEL, f"Fig. {number}: static weights of Table 1, {comp} component"))
        if comp == "Energy":
            figures.append(("fig11_energy_length.png", "Balanced", names, "length",
                            f"episode length (mean of last {GOAL_WINDOW} episodes)",
                            "Fig. 11: episode length of the Energy experiments"))
    figures.append(("fig13_dylam_vs_balanced.png", "Balanced", ["DyLam"], "goal", GOAL_LABEL,
                    "Fig. 13: DyLam against Balanced static weights"))
    return sorted(figures)


def _groups(runs, names, source):
    groups, missing = {}, []
    for name in names:
        dirs = with_rows(runs.get(name, []), source)
        if dirs:
            groups[name] = dirs
        else:
            missing.append(name)
    return groups, missing


def _report(path, missing):
    note = f"  (without {', '.join(missing)}: no runs with data)" if missing else ""
    print(f"wrote {path}{note}")


def _skip(filename, names, source):
    print(f"skipped {filename}: no runs with rows in {source} for {', '.join(names)}")


def _draw_goal_figure(runs, out_dir, filename, reference, names, column, ylabel, title):
    groups, missing = _groups(runs, ([reference] if reference else []) + names, "metrics.csv")
    if not any(n in groups for n in names):
        _skip(filename, names, "metrics.csv")
        return None
    path = plot_groups(groups, column, os.path.join(out_dir, filename), ylabel,
                       window=GOAL_WINDOW, title=title + " (mean +- s.e. over seeds)")
    _report(path, missing)
    return path


def draw_all(runs, out_dir, loss_window=50):
    """Every figure the runs allow; returns the paths written."""
    os.makedirs(out_dir, exist_ok=True)
    written = []
    balanced = with_rows(runs.get("Balanced", []), METRICS)
    if balanced:
        path = plot_components(balanced, os.path.join(out_dir, "fig07_balanced_components.png"),
                               GOAL_WINDOW, "Fig. 7: every component of the Balanced "
                               "experiment (mean +- s.e. over seeds)")
        _report(path, [])
        written.append(path)
    else:
        _skip("fig07_balanced_components.png", ["Balanced"], METRICS)
    for figure in _goal_figures():
        path = _draw_goal_figure(runs, out_dir, *figure)
        written += [path] if path else []

    dylam = with_rows(runs.get("DyLam", []), "weights.csv")
    if dylam:
        path = plot_weights_mean(dylam, os.path.join(out_dir, "fig14_dylam_weights.png"),
                                 "Fig. 14: DyLam's weights on VSSStrat (mean +- s.e. over seeds)")
        _report(path, [])
        written.append(path)
    else:
        _skip("fig14_dylam_weights.png", ["DyLam"], "weights.csv")

    path = _draw_goal_figure(runs, out_dir, "fig18a_smoothing_goal.png", None,
                             ["DyLam_tau0", *SMOOTHED], "goal", GOAL_LABEL,
                             "Fig. 18a: DyLam with and without smoothing of lambda")
    written += [path] if path else []

    filename = "fig18b_smoothing_policy_loss.png"
    groups = {}
    for name in ("DyLam_tau0", *SMOOTHED):
        dirs = [d for d in runs.get(name, []) if actor_loss_series(d)[1].size >= loss_window]
        if dirs:
            groups[name] = dirs
    if "DyLam_tau0" not in groups or len(groups) < 2:
        print(f"skipped {filename}: needs runs of DyLam_tau0 and of {' or '.join(SMOOTHED)} "
              f"with at least {loss_window} iterations of actor loss (have: "
              f"{', '.join(groups) or 'none'})")
        return written
    path = plot_policy_loss(groups, os.path.join(out_dir, filename), loss_window)
    _report(path, [])
    written.append(path)
    print("actor (policy) loss after the warm-up, mean over seeds +- s.e.:")
    windows = f"variance in {loss_window}-iteration windows"
    print(f"{'experiment':<20}{'seeds':>6}{'variance':>24}{windows:>40}")
    stats = {}
    for name, dirs in groups.items():
        v = policy_loss_variance(dirs, loss_window)
        stats[name] = v.mean(axis=0)
        cells = []
        for col in range(2):
            mean, se = mean_and_stderr(v[:, col:col + 1])
            cells.append(f"{mean[0]:.4g} +- {se[0]:.2g}" if len(dirs) > 1 else f"{mean[0]:.4g}")
        print(f"{name:<20}{len(dirs):>6}{cells[0]:>24}{cells[1]:>40}")
    for name in [n for n in SMOOTHED if n in stats]:
        for col, what in ((0, "whole run"), (1, f"{loss_window}-iteration windows")):
            ratio = stats[name][col] / stats["DyLam_tau0"][col]
            print(f"{name}: smoothing changes the policy-loss variance by "
                  f"{100 * (ratio - 1):+.0f}% and its standard deviation by "
                  f"{100 * (np.sqrt(ratio) - 1):+.0f}% ({what}; Section 6.1 reports about -80% "
                  "in the standard deviation)")
    return written


def main(argv=None):
    p = ArgumentParser(prog="python -m dylam_np.thesis_figures",
                       description=__doc__.split("\n")[0])
    p.add_argument("sweep_dirs", nargs="+", metavar="SWEEP_DIR",
                   help="directory of run directories <experiment>__<seed>")
    p.add_argument("--out", type=nonblank,
                   help="where to write the figures (default SWEEP_DIR/figures)")
    p.add_argument("--loss-window", type=int, default=50,
                   help="iterations per window of the rolling policy-loss deviation (default 50)")
    try:
        args = p.parse_args(argv)
        check_backend()
        for d in args.sweep_dirs:
            if not os.path.isdir(d):
                raise UsageError(f"{d!r} is not a directory")
        if args.loss_window < 2:
            raise UsageError(f"--loss-window must be at least 2, got {args.loss_window}")
        runs = discover(args.sweep_dirs)
        check_runs(runs)  # before anything is drawn or written
    except UsageError as e:
        return report(p.prog, e)
    if not runs:
        return report(p.prog, UsageError(f"no run directories <experiment>__<seed> in "
                                         f"{', '.join(args.sweep_dirs)}"))
    out = args.out or os.path.join(args.sweep_dirs[0], "figures")
    try:
        refuse_shipped(out)
        lock = DirLock(out).acquire()  # one writer of the figures' directory
    except UsageError as e:
        return report(p.prog, e)
    print("runs: " + ", ".join(f"{e} x{len(d)}" for e, d in runs.items()))
    try:
        draw_all(runs, out, args.loss_window)
    except OSError as e:
        print(f"{p.prog}: error: writing {out!r} failed: {e.strerror or e}", file=sys.stderr)
        return 1
    finally:
        lock.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
