"""Figures drawn from run directories' CSV files (never from live training state).

``plot_run(dir)`` draws one run: return and success rate against steps (like Fig. 15) and
the weights against steps (like Figs. 14 and 16). ``plot_groups`` draws several groups of
runs (e.g. DyLam and scalar PPO over 3 seeds) as mean curves with the standard error
shaded, the way the thesis shows every result.
"""
import os
import warnings

import numpy as np

from .run_dir import CONFIG, METRICS, WEIGHTS, load_csv, read_config


def running_mean(x, window=100):
    """Mean of the last ``window`` values at each index (fewer at the start)."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return x
    c = np.cumsum(np.insert(x, 0, 0.0))
    idx = np.arange(1, x.size + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo)


def episode_return(metrics):
    """The original return where the env has one, else the sum of the components."""
    orig = metrics.get("original_return")
    if orig is not None and orig.size and not np.all(np.isnan(orig)):
        return orig
    comps = [v for k, v in metrics.items() if k.startswith("return_")]
    return np.sum(comps, axis=0)


def rolling_std(x, window):
    """Standard deviation (ddof=1) of each run of ``window`` consecutive values,
    ``out[k] = std(x[k : k + window])``; empty if ``x`` is shorter than ``window``."""
    x = np.asarray(x, dtype=np.float64)
    if window < 2 or x.size < window:
        return np.empty(0)
    x = x - x.mean()  # a shift leaves the variance alone and keeps the sums small
    c1 = np.cumsum(np.insert(x, 0, 0.0))
    c2 = np.cumsum(np.insert(x * x, 0, 0.0))
    s1 = c1[window:] - c1[:-window]
    s2 = c2[window:] - c2[:-window]
    var = (s2 - s1 * s1 / window) / (window - 1)  # sum (x - mean)^2 / (n - 1)
    return np.sqrt(np.maximum(var, 0.0))


def success_column(metrics):
    for key in ("landed", "goal"):
        if key in metrics:
            return key
    return None


def _figure(figsize, ncols=1):
    """A figure and its axes, drawn off-screen without touching pyplot's global state
    (so calling this from a notebook does not change the notebook's backend)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    axes = fig.subplots(1, ncols, squeeze=False)
    return fig, axes


def plot_run(run_dir, window=100):
    """Draw ``return.png`` and ``weights.png`` in ``run_dir``; returns the paths written."""
    written = []
    metrics = load_csv(os.path.join(run_dir, METRICS))
    succ = success_column(metrics)
    if metrics["step"].size:
        n_panels = 2 if succ else 1
        fig, axes = _figure((5.5 * n_panels, 3.8), n_panels)
        ax = axes[0, 0]
        ax.plot(metrics["step"], running_mean(episode_return(metrics), window))
        ax.set_xlabel("environment steps")
        ax.set_ylabel(f"episode return (mean of last {window})")
        if "original_return" in metrics and not np.all(np.isnan(metrics["original_return"])):
            ax.axhline(200, color="grey", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
        if succ:
            ax = axes[0, 1]
            ax.plot(metrics["step"], running_mean(metrics[succ], window))
            ax.set_xlabel("environment steps")
            ax.set_ylabel({"landed": "landing rate", "goal": "goal score"}[succ]
                          + f" (mean of last {window})")
            ax.grid(alpha=0.3)
        fig.suptitle(os.path.basename(os.path.normpath(run_dir)), fontsize=9)
        fig.tight_layout()
        path = os.path.join(run_dir, "return.png")
        fig.savefig(path, dpi=110)
        written.append(path)
    weights = load_csv(os.path.join(run_dir, WEIGHTS))
    if weights["step"].size:
        fig, ax = _figure((6.5, 3.8))
        ax = ax[0, 0]
        for name, col in weights.items():
            if name.startswith("lambda_"):
                ax.plot(weights["step"], col, label=name[len("lambda_"):])
        ax.set_xlabel("environment steps")
        ax.set_ylabel("lambda")
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = os.path.join(run_dir, "weights.png")
        fig.savefig(path, dpi=110)
        written.append(path)
    return written


def curve_on_grid(steps, values, grid, window=100):
    """A run's running-mean curve, sampled at ``grid`` (NaN before its first point)."""
    y = running_mean(values, window)
    out = np.interp(grid, steps, y) if len(steps) else np.full(len(grid), np.nan)
    if len(steps):
        out[grid < steps[0]] = np.nan
        out[grid > steps[-1]] = np.nan
    return out


def rolling_std_on_grid(steps, values, grid, window):
    """``rolling_std(values, window)`` sampled at ``grid``, each window's deviation placed at
    the step of its last value (NaN before the first full window); ``values`` needs at
    least ``window`` entries."""
    return np.where(grid < steps[window - 1], np.nan,
                    np.interp(grid, steps[window - 1:], rolling_std(values, window)))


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


def plot_groups(groups, column, out_path, ylabel, grid_points=200, window=100, hline=None,
                source="metrics.csv", title=None):
    """Mean over seeds with the standard error shaded, one curve per group.

    ``groups`` maps a label to a list of run directories; ``column`` is a CSV column
    (``"original_return"``, ``"landed"``, ``"lambda_X"``, ...) of ``source``.
    """
    fig, ax = _figure((6.5, 4))
    ax = ax[0, 0]
    for label, dirs in groups.items():
        data = [load_csv(os.path.join(d, source)) for d in distinct_runs(dirs)]
        data = [d for d in data if d["step"].size]
        if not data:
            continue
        top = min(d["step"][-1] for d in data)  # the range every run covers
        grid = np.linspace(0, top, grid_points)
        w = window if source == "metrics.csv" else 1
        ys = [curve_on_grid(d["step"], episode_return(d) if column == "return" else d[column],
                            grid, w) for d in data]
        mean, se = mean_and_stderr(ys)
        ax.plot(grid, mean, label=f"{label} (n={len(data)})")
        ax.fill_between(grid, mean - se, mean + se, alpha=0.25)
    if hline is not None:
        ax.axhline(hline, color="grey", ls="--", lw=0.8)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    return out_path


def plot_weights_mean(dirs, out_path, title=None, grid_points=200):
    """Each lambda_i over steps, mean over the runs with the standard error shaded
    (the thesis's Figs. 14 and 16)."""
    data = [load_csv(os.path.join(d, WEIGHTS)) for d in distinct_runs(dirs)]
    data = [d for d in data if d["step"].size]
    if not data:
        return None
    grid = np.linspace(0, min(d["step"][-1] for d in data), grid_points)
    fig, ax = _figure((7, 4))
    ax = ax[0, 0]
    for name in [k for k in data[0] if k.startswith("lambda_")]:
        mean, se = mean_and_stderr([curve_on_grid(d["step"], d[name], grid, 1) for d in data])
        ax.plot(grid, mean, label=name[len("lambda_"):])
        ax.fill_between(grid, mean - se, mean + se, alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("lambda")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    return out_path


def plot_components(dirs, out_path, window=100, title=None, grid_points=200, ylabel=None):
    """Every component's episode return (the ``return_<name>`` columns of metrics.csv),
    one panel each, mean over the runs with the standard error shaded (the thesis's Fig. 7)."""
    data = [load_csv(os.path.join(d, METRICS)) for d in distinct_runs(dirs)]
    data = [d for d in data if d["step"].size]
    if not data:
        return None
    names = [k for k in data[0] if k.startswith("return_")]
    grid = np.linspace(0, min(d["step"][-1] for d in data), grid_points)
    fig, axes = _figure((3.2 * len(names), 3.4), len(names))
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
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    return out_path
