"""Learning curves of groups of runs, drawn from their CSV files (never from live training).

``plot_groups`` draws several groups of runs (e.g. DyLam and scalar PPO over 3 seeds) as mean
curves with the standard error shaded, the way the thesis shows every result;
``plot_weights_mean`` and ``plot_components`` the mean weights and component returns;
``plot_improvement`` and ``plot_bars`` the comparisons' summaries. Each takes ``out_path=None``
to return the figure instead of saving it. Curves of runs of different lengths are sampled on
one grid (``on_grid``), leaving out a NaN (a missing value), before a run's first value, after
its last, and in gaps. One run's own figures are ``runs/run_plots.py``'s; DyLam's weights
beside the returns that move them, ``dylam_run.py``'s.
"""
import os
import warnings

import numpy as np

from ..runs.run_dir import CONFIG, METRICS, WEIGHTS, load_csv, read_config
from ..runs.run_plots import finish, new_figure
from ..runs.smoothing import curve_on_grid, episode_return


def distinct_runs(dirs):
    """``dirs``; ``ValueError`` (one line) if a directory, or a seed of their config.json,
    comes twice: a group's curve is a mean over seeds, and two copies of a run are not two."""
    seen = {}
    for d in dirs:
        seed = (read_config(d).get("seed") if os.path.isfile(os.path.join(d, CONFIG))
                else None)
        for key in (("the same run", os.path.realpath(d)), (f"seed {seed}", seed)):
            if key[1] is not None and key in seen:
                raise ValueError(f"{seen[key]!r} and {d!r} are {key[0]}: a group averages "
                                 "distinct seeds")
            seen[key] = d
    return list(dirs)


def mean_and_stderr(curves):
    """Mean over runs and standard error (std / sqrt(n), ddof=1), ignoring NaN."""
    curves = np.asarray(curves, dtype=np.float64)
    n = np.sum(~np.isnan(curves), axis=0)
    with warnings.catch_warnings():  # columns where no run has data yet are NaN, silently
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(curves, axis=0)
        std = np.nanstd(curves, axis=0, ddof=1) if curves.shape[0] > 1 else np.zeros(curves.shape[1])
    return mean, np.where(n > 1, std / np.sqrt(np.maximum(n, 1)), 0.0)


def _iqm_band(ys, reps=1000):
    """IQM over runs with its 95% bootstrap interval (``experiments.stats.iqm_curve_ci``) at every
    point every run has; NaN elsewhere."""
    from ..experiments.stats import iqm_curve_ci
    y = np.asarray(ys, dtype=np.float64)
    ok = np.all(np.isfinite(y), axis=0)
    out = np.full((3, y.shape[1]), np.nan)
    if ok.any():
        out[:, ok] = iqm_curve_ci(y[:, ok], reps=reps)
    return out


def full_window_step(max_episode_steps, num_envs, window=100):
    """The first step count from which a run's ``window``-episode running mean is over a full
    ``window`` episodes, whatever the episodes' lengths. Before it a point of ``metrics.csv``
    (or of a summary) may average a handful of episodes, or one.

    The bound: ``num_envs`` sub-environments step together; the step counter counts at most
    ``num_envs`` transitions per vector step (``core.agent.Agent.global_step``), and an episode
    takes at most ``max_episode_steps`` transitions plus the uncounted reset step of
    Gymnasium's next-step autoreset. So at ``s`` counted steps each sub-environment has run
    at least ``s / num_envs`` vector steps and finished at least
    ``floor(s / (num_envs * (max_episode_steps + 1)))`` episodes; ``window`` of them need
    ``num_envs * ceil(window / num_envs) * (max_episode_steps + 1)`` steps.
    """
    for name, v in (("max_episode_steps", max_episode_steps), ("num_envs", num_envs),
                    ("window", window)):
        if int(v) != v or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    per_env = -(-int(window) // int(num_envs))
    return int(num_envs) * per_env * (int(max_episode_steps) + 1)


def _runs_from(data, start):
    """Each table of ``data`` without its rows before step ``start`` (None: all rows), and
    the first step of the grid: 0, or with ``start`` the latest first row of the runs, so
    that every drawn point averages every run."""
    if start is None:
        return [d for d in data if d["step"].size], 0.0
    data = [{k: v[d["step"] >= start] for k, v in d.items()} for d in data]
    data = [d for d in data if d["step"].size]
    return data, max((d["step"][0] for d in data), default=0.0)


def plot_groups(groups, column, out_path, ylabel, grid_points=200, window=100, hline=None,
                source="metrics.csv", title=None, band="se", start=None):
    """Mean over seeds with the standard error shaded, one curve per group; with ``band``
    "iqm", the interquartile mean over seeds with its 95% bootstrap interval shaded
    (rliable's IQM curves, ``experiments.stats.iqm_curve_ci``).

    ``groups`` maps a label to a list of run directories; ``column`` is a CSV column
    (``"original_return"``, ``"landed"``, ``"lambda_X"``, ...) of ``source``. With ``start``
    (a step, e.g. ``full_window_step(...)``) each run's rows before it are left out and the
    curves begin where every run has a row. Returns ``out_path``, or the figure if
    ``out_path`` is None (``finish``).
    """
    if band not in ("se", "iqm"):
        raise ValueError(f"band must be 'se' or 'iqm', got {band!r}")
    fig, ax = new_figure((6.5, 4))
    ax = ax[0, 0]
    for label, dirs in groups.items():
        data, first = _runs_from([load_csv(os.path.join(d, source)) for d in distinct_runs(dirs)],
                                 start)
        if not data:
            continue
        top = min(d["step"][-1] for d in data)  # the range every run covers
        grid = np.linspace(first, top, grid_points)
        w = window if source == "metrics.csv" else 1
        ys = [curve_on_grid(d["step"], episode_return(d) if column == "return" else d[column],
                            grid, w) for d in data]
        if band == "iqm":
            mean, low, high = _iqm_band(ys)
        else:
            mean, se = mean_and_stderr(ys)
            low, high = mean - se, mean + se
        ax.plot(grid, mean, label=f"{label} (n={len(data)})")
        ax.fill_between(grid, low, high, alpha=0.25)
    if hline is not None:
        ax.axhline(hline, color="grey", ls="--", lw=0.8)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return finish(fig, out_path)


def plot_weights_mean(dirs, out_path, title=None, grid_points=200, legend="outside"):
    """Each lambda_i over steps, mean over the runs with the standard error shaded
    (the thesis's Figs. 14 and 16); the path, or the figure (``finish``), or None without rows.

    ``legend`` "outside" (the default) puts the components' names in one column to the right
    of the axes, where they hide no curve (the weights start together near 1/N, where a
    legend inside would sit on them); "inside" lets matplotlib pick the emptiest corner;
    "panels" draws small multiples instead, one panel per component titled with its name, on
    shared axes (for many components, ten curves on one axes cannot be told apart).
    """
    if legend not in ("outside", "inside", "panels"):
        raise ValueError(f"legend must be 'outside', 'inside' or 'panels', got {legend!r}")
    data = [load_csv(os.path.join(d, WEIGHTS)) for d in distinct_runs(dirs)]
    data = [d for d in data if d["step"].size]
    if not data:
        return None
    grid = np.linspace(0, min(d["step"][-1] for d in data), grid_points)
    names = [k for k in data[0] if k.startswith("lambda_")]
    if legend == "panels":
        return _weights_panels(data, names, grid, title, out_path)
    fig, ax = new_figure((8.2, 4) if legend == "outside" else (7, 4))
    ax = ax[0, 0]
    for name in names:
        mean, se = mean_and_stderr([curve_on_grid(d["step"], d[name], grid, 1) for d in data])
        ax.plot(grid, mean, label=name[len("lambda_"):])
        ax.fill_between(grid, mean - se, mean + se, alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("lambda")
    if title:
        ax.set_title(title, fontsize=9)
    if legend == "outside":
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  frameon=False)
    else:
        ax.legend(fontsize=7, ncol=2, loc="best")
    ax.grid(alpha=0.3)
    return finish(fig, out_path)


def _weights_panels(data, names, grid, title, out_path, ncols=5):
    """``plot_weights_mean``'s small multiples: one panel per weight, shared axes, steps in
    millions, each curve labelled with its component (``drawn`` reads it back)."""
    from matplotlib.ticker import MaxNLocator

    nrows = -(-len(names) // ncols)
    fig, axes = new_figure((8.6, 1.9 * nrows + 0.6), ncols=ncols, nrows=nrows)
    top = max(float(np.nanmax(d[n])) for d in data for n in names)
    for k, ax in enumerate(axes.flat):
        if k >= len(names):
            ax.set_visible(False)
            continue
        name = names[k]
        mean, se = mean_and_stderr([curve_on_grid(d["step"], d[name], grid, 1) for d in data])
        ax.plot(grid / 1e6, mean, color=f"C{k % 10}", label=name[len("lambda_"):])
        ax.fill_between(grid / 1e6, mean - se, mean + se, color=f"C{k % 10}", alpha=0.2)
        ax.set_title(name[len("lambda_"):], fontsize=10)
        ax.set_ylim(0, 1.05 * top)
        ax.xaxis.set_major_locator(MaxNLocator(3))
        ax.yaxis.set_major_locator(MaxNLocator(3))
        ax.grid(alpha=0.3)
        if k % ncols:
            ax.tick_params(labelleft=False)
        else:
            ax.set_ylabel("lambda")
        if k < len(names) - ncols:
            ax.tick_params(labelbottom=False)
        else:
            ax.set_xlabel("steps (M)")
    if title:
        fig.suptitle(title, fontsize=10)
    return finish(fig, out_path)


def plot_components(dirs, out_path, window=100, title=None, grid_points=200, ylabel=None,
                    start=None):
    """Every component's episode return (the ``return_<name>`` columns of metrics.csv),
    one panel each, mean over the runs with the standard error shaded (the thesis's Fig. 7);
    ``start`` as in ``plot_groups``; the path, or the figure (``finish``), or None without
    rows."""
    data, first = _runs_from([load_csv(os.path.join(d, METRICS)) for d in distinct_runs(dirs)],
                             start)
    if not data:
        return None
    names = [k for k in data[0] if k.startswith("return_")]
    grid = np.linspace(first, min(d["step"][-1] for d in data), grid_points)
    fig, axes = new_figure((3.2 * len(names), 3.4), len(names))
    for ax, name in zip(axes[0], names):
        mean, se = mean_and_stderr([curve_on_grid(d["step"], d[name], grid, window)
                                    for d in data])
        ax.plot(grid, mean, label=f"n={len(data)}")
        ax.fill_between(grid, mean - se, mean + se, alpha=0.25)
        ax.set_title(name[len("return_"):], fontsize=9)
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(ylabel or f"episode return (mean of last {window})")
    axes[0, 0].legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    return finish(fig, out_path)


def plot_improvement(probabilities, reference, out_path, title=None):
    """rliable's probability-of-improvement plot: per arm, ``P(reference > arm)`` with its
    interval, ``probabilities`` ``{arm: (p, low, high)}``; 0.5 is a tie. The path, or the
    figure (``finish``)."""
    fig, ax = new_figure((6.5, 0.45 * len(probabilities) + 1.2))
    ax = ax[0, 0]
    arms = list(probabilities)
    p, low, high = (np.array([probabilities[a][k] for a in arms]) for k in range(3))
    y = np.arange(len(arms))
    ax.errorbar(p, y, xerr=[p - low, high - p], fmt="o", capsize=3)
    ax.axvline(0.5, color="grey", ls="--", lw=0.8)
    ax.set_yticks(y, arms)
    ax.set_xlim(0, 1)
    ax.set_xlabel(f"P({reference} > arm): final return, 95% bootstrap interval")
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    return finish(fig, out_path)


def plot_bars(names, series, out_path=None, ylabel=None, title=None):
    """Grouped bars: for each of ``names``, one bar per entry of ``series`` (``{label:
    values}``, a value per name each), side by side in the order given. ``ValueError`` for
    a series of another length. The path, or the figure (``finish``)."""
    names = list(names)
    fig, ax = new_figure((max(6.5, 0.95 * len(names) + 2.5), 3.4))
    ax = ax[0, 0]
    k = len(series)
    width = 0.8 / max(k, 1)
    x = np.arange(len(names))
    for j, (label, values) in enumerate(series.items()):
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (len(names),):
            raise ValueError(f"series {label!r} has {values.size} values for {len(names)} names")
        ax.bar(x + (j - (k - 1) / 2) * width, values, width, label=label, color=f"C{j}")
    ax.set_xticks(x, names, fontsize=10)
    if ylabel:
        ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    return finish(fig, out_path)
