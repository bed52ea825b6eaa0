"""Figures drawn from run directories' CSV files (never from live training state).

``plot_run(dir)`` draws one run: return and success rate against steps (like Fig. 15) and
the weights against steps (like Figs. 14 and 16). ``plot_groups`` draws several groups of
runs (e.g. DyLam and scalar PPO over 3 seeds) as mean curves with the standard error
shaded, the way the thesis shows every result. Each takes ``out_path=None`` to return the
figure instead of saving it, and ``check_drawn(fig)`` refuses a figure with an axes that
shows nothing or a curve of fewer than two finite points. A NaN in a CSV column is a missing
value: the running mean, the rolling standard deviation and the sampling on a grid leave it
out (before a run's first value, after its last, and in gaps).
"""
import os
import warnings

import numpy as np

from .run_dir import CONFIG, METRICS, WEIGHTS, is_summary, load_csv, read_config, read_table


def running_mean(x, window=100):
    """Mean of the finite values among the last ``window`` at each index (fewer at the
    start); NaN where those ``window`` values hold none (a NaN marks a missing value)."""
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    total = np.cumsum(np.insert(np.where(ok, x, 0.0), 0, 0.0))
    count = np.cumsum(np.insert(ok, 0, False))
    idx = np.arange(1, x.size + 1)
    lo = np.maximum(idx - window, 0)
    n = count[idx] - count[lo]
    return np.where(n > 0, (total[idx] - total[lo]) / np.maximum(n, 1), np.nan)


def episode_return(metrics):
    """The original return where the env has one, else the sum of the components."""
    orig = metrics.get("original_return")
    if orig is not None and orig.size and not np.all(np.isnan(orig)):
        return orig
    comps = [v for k, v in metrics.items() if k.startswith("return_")]
    return np.sum(comps, axis=0)


def rolling_std(x, window):
    """Standard deviation (ddof=1) of the finite values of each run of ``window`` consecutive
    entries, ``out[k] = std(x[k : k + window])`` leaving NaN out (NaN where fewer than two
    are finite); empty if ``x`` is shorter than ``window``."""
    x = np.asarray(x, dtype=np.float64)
    if window < 2 or x.size < window:
        return np.empty(0)
    ok = np.isfinite(x)
    # a shift leaves the variance alone and keeps the sums small
    x = np.where(ok, x - (x[ok].mean() if ok.any() else 0.0), 0.0)
    c0, c1, c2 = (np.cumsum(np.insert(v, 0, 0.0)) for v in (ok.astype(float), x, x * x))
    n, s1, s2 = (c[window:] - c[:-window] for c in (c0, c1, c2))
    with np.errstate(invalid="ignore", divide="ignore"):
        var = (s2 - s1 * s1 / n) / (n - 1)  # sum (x - mean)^2 / (n - 1)
    return np.where(n >= 2, np.sqrt(np.maximum(var, 0.0)), np.nan)


def success_column(metrics):
    for key in ("landed", "goal"):
        if key in metrics:
            return key
    return None


def _figure(figsize, ncols=1, nrows=1):
    """A figure and its axes (``[nrows, ncols]``), drawn off-screen without touching
    pyplot's global state (so calling this from a notebook does not change the notebook's
    backend)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def finish(fig, out_path):
    """Lay ``fig`` out; save it to ``out_path`` and return the path, or return the figure
    itself if ``out_path`` is None (for a notebook or a test to look at what is drawn)."""
    fig.tight_layout()
    if out_path is None:
        return fig
    fig.savefig(out_path, dpi=110)
    return out_path


class EmptyFigure(ValueError):
    """A figure with an axes that shows no data, or a curve of fewer than two points."""


def _finite_points(xy):
    xy = np.ma.filled(np.ma.asarray(xy, dtype=np.float64), np.nan).reshape(-1, 2)
    return int(np.sum(np.all(np.isfinite(xy), axis=1)))


def check_drawn(fig):
    """``EmptyFigure`` (naming each axes and line) unless every visible axes of ``fig`` holds
    at least one finite data point (of a line, a shaded band, a bar or an image in data
    coordinates; a reference line such as ``axhline`` or a band such as ``axvspan`` is not
    data) and every line drawn as a curve (with a line style, not markers alone) has at
    least two finite points."""
    problems = []
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible():
            continue
        where = ax.get_title() or ax.get_ylabel() or f"axes {k}"
        points = len(ax.images)
        for line in ax.get_lines():
            n = _finite_points(np.column_stack(line.get_data()))
            if line.get_transform() == ax.transData:
                points += n
            if line.get_linestyle() not in ("None", "", " ") and n < 2:
                problems.append(f"{where!r}: curve {line.get_label()!r} has {n} finite "
                                "point(s)")
        for collection in ax.collections:
            if collection.get_transform() == ax.transData:
                points += sum(_finite_points(p.vertices) for p in collection.get_paths())
            else:  # a scatter: its points are its offsets, in data coordinates
                points += _finite_points(collection.get_offsets())
        for patch in ax.patches:  # bars: rectangles placed in data coordinates
            if patch.get_data_transform() == ax.transData:
                points += _finite_points(
                    patch.get_patch_transform().transform(patch.get_path().vertices))
        if points == 0:
            problems.append(f"{where!r}: no finite data point")
    if problems:
        raise EmptyFigure("; ".join(problems))
    return fig


def run_figures(run_dir, window=100):
    """``{"return.png": Figure, "weights.png": Figure}`` of one run (those it has rows for):
    return and success rate against steps, and the weights against steps."""
    figures = {}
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
        figures["return.png"] = fig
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
        figures["weights.png"] = fig
    return figures


def plot_run(run_dir, window=100):
    """Draw ``run_figures`` into ``return.png`` and ``weights.png`` in ``run_dir``; returns
    the paths written."""
    return [finish(fig, os.path.join(run_dir, name))
            for name, fig in run_figures(run_dir, window).items()]


def on_grid(steps, y, grid):
    """``y`` at ``steps`` sampled at ``grid``: linear between its finite points (across a gap
    of NaN too), NaN before the first of them and after the last."""
    steps, y, grid = (np.asarray(v, dtype=np.float64) for v in (steps, y, grid))
    ok = np.isfinite(y)
    if not ok.any():
        return np.full(grid.shape, np.nan)
    s, v = steps[ok], y[ok]
    return np.where((grid < s[0]) | (grid > s[-1]), np.nan, np.interp(grid, s, v))


def curve_on_grid(steps, values, grid, window=100):
    """A run's running-mean curve (``running_mean``), sampled at ``grid`` (``on_grid``)."""
    return on_grid(steps, running_mean(values, window), grid)


def rolling_std_on_grid(steps, values, grid, window):
    """The rolling standard deviation of the finite ``values`` (``rolling_std`` of each
    ``window`` consecutive ones; NaN rows are not iterations of the loss) sampled at
    ``grid``, each window's deviation placed at the step of its last value: NaN before the
    first full window, after the last value, and everywhere with fewer than ``window``."""
    steps, values = np.asarray(steps, dtype=np.float64), np.asarray(values, dtype=np.float64)
    ok = np.isfinite(values)
    steps, values = steps[ok], values[ok]
    if values.size < max(window, 2):
        return np.full(np.shape(grid), np.nan)
    return on_grid(steps[window - 1:], rolling_std(values, window), grid)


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
    """IQM over runs with its 95% bootstrap interval (``stats.iqm_curve_ci``) at every
    point every run has; NaN elsewhere."""
    from .stats import iqm_curve_ci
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
    ``num_envs`` transitions per vector step (``agent.Agent.global_step``), and an episode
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
    (rliable's IQM curves, ``stats.iqm_curve_ci``).

    ``groups`` maps a label to a list of run directories; ``column`` is a CSV column
    (``"original_return"``, ``"landed"``, ``"lambda_X"``, ...) of ``source``. With ``start``
    (a step, e.g. ``full_window_step(...)``) each run's rows before it are left out and the
    curves begin where every run has a row. Returns ``out_path``, or the figure if
    ``out_path`` is None (``finish``).
    """
    if band not in ("se", "iqm"):
        raise ValueError(f"band must be 'se' or 'iqm', got {band!r}")
    fig, ax = _figure((6.5, 4))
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
    legend inside would sit on them); "inside" lets matplotlib pick the emptiest corner.
    """
    if legend not in ("outside", "inside"):
        raise ValueError(f"legend must be 'outside' or 'inside', got {legend!r}")
    data = [load_csv(os.path.join(d, WEIGHTS)) for d in distinct_runs(dirs)]
    data = [d for d in data if d["step"].size]
    if not data:
        return None
    grid = np.linspace(0, min(d["step"][-1] for d in data), grid_points)
    fig, ax = _figure((8.2, 4) if legend == "outside" else (7, 4))
    ax = ax[0, 0]
    for name in [k for k in data[0] if k.startswith("lambda_")]:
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
    return finish(fig, out_path)


def plot_improvement(probabilities, reference, out_path, title=None):
    """rliable's probability-of-improvement plot: per arm, ``P(reference > arm)`` with its
    interval, ``probabilities`` ``{arm: (p, low, high)}``; 0.5 is a tie. The path, or the
    figure (``finish``)."""
    fig, ax = _figure((6.5, 0.45 * len(probabilities) + 1.2))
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


def dylam_ranges(config, where="the run"):
    """``(r_min, r_max)`` of a DyLam run's ``config.json`` as arrays; ``ValueError`` (one
    line) unless its weighting is DyLam with ranges set by hand (with ``--ranges auto`` they
    move during the run, and ``ranges.csv`` holds them)."""
    if config.get("weighting") != "dylam":
        raise ValueError(f"{where} is not a DyLam run (its weighting is "
                         f"{config.get('weighting')!r})")
    ranges = config.get("ranges")
    if not isinstance(ranges, list):
        raise ValueError(f"{where} has ranges {ranges!r}, not [R_min, R_max] set by hand")
    return np.asarray(ranges[0], dtype=np.float64), np.asarray(ranges[1], dtype=np.float64)


def plot_dylam_run(run_dir, out_path=None, window=100, lambda_window=10, title=None, start=None):
    """DyLam at work on a logged run, in the three panels Chapter 4 draws for a toy stream
    (the thesis's Figs. 14 and 16 with what moves the weights beside them):

    1. each component's episode return (a run's running mean over ``window`` episodes; a
       summary's rows, already a 100-episode mean, as they are) with its ``R_max`` dotted
       in the same colour;
    2. ``zeta`` of that return, Eq. 4.6 (``weighting.inverse_score``): 0 at or above
       ``R_max``, 1 at or below ``R_min``. DyLam applied Eq. 4.6 to the mean of its last E
       episodes, smoothed by Eq. 4.5, so this is Eq. 4.6 of another average than the one
       the run used (``explorer.recompute`` redoes the run's own);
    3. each ``lambda_i`` the run used (its ``weights.csv``), Eq. 4.7: thin, the value at
       each logged step; thick, its running mean over ``lambda_window`` of them (without
       smoothing, tau = 0, the weights follow the last E episodes and jump).

    One line per component in the first two panels (and a dotted ``R_max`` per component
    in the first), two per component in the third. With ``start`` (a step, e.g.
    ``full_window_step(...)``) every panel leaves out what was logged before it: the returns
    (and their ``zeta``) where a running mean holds fewer than ``window`` episodes, and the
    weights of those steps (each running mean is still taken over everything logged). The
    three panels share one x range, from the first step drawn in any of them to the last,
    so a step is at the same place in each. ``ValueError`` unless ``run_dir`` is a DyLam run
    with ranges set by hand. The path, or the figure (``finish``).
    """
    from .weighting import inverse_score
    config = read_config(run_dir)
    r_min, r_max = dylam_ranges(config, repr(run_dir))
    names = config["reward_names"]
    metrics = read_table(run_dir, METRICS, config=config)
    weights = read_table(run_dir, WEIGHTS, config=config)
    w = 1 if is_summary(config) else window
    fig, axes = _figure((13, 3.4), 3)
    first = start if start is not None else -np.inf
    shown, shown_w = metrics["step"] >= first, weights["step"] >= first
    for i, name in enumerate(names):
        color = f"C{i % 10}"
        ret = running_mean(metrics[f"return_{name}"], w)[shown]
        axes[0, 0].plot(metrics["step"][shown], ret, color=color, lw=1.2, label=name)
        axes[0, 0].axhline(r_max[i], color=color, ls=":", lw=1)
        axes[0, 1].plot(metrics["step"][shown], inverse_score(ret, r_min[i], r_max[i]),
                        color=color, lw=1.2, label=name)
        lam = weights[f"lambda_{name}"]
        axes[0, 2].plot(weights["step"][shown_w], lam[shown_w], color=color, lw=0.6, alpha=0.35)
        axes[0, 2].plot(weights["step"][shown_w], running_mean(lam, lambda_window)[shown_w],
                        color=color, lw=1.5, label=name)
    mean_of = "a 100-episode mean" if w == 1 else f"mean of last {w}"
    axes[0, 0].set_title(f"return ({mean_of}); dotted: its $R_{{max}}$", fontsize=9)
    axes[0, 1].set_title(r"Eq. 4.6: $\zeta$ of that return", fontsize=9)
    axes[0, 2].set_title(r"Eq. 4.7: the $\lambda$ the run used" + (
        f" (thick: mean of {lambda_window})" if lambda_window > 1 else ""), fontsize=9)
    axes[0, 1].set_ylim(-0.05, 1.05)
    drawn = np.concatenate([metrics["step"][shown], weights["step"][shown_w]])
    for ax in axes[0]:
        if drawn.size and drawn.max() > drawn.min():  # one x range for the three panels
            ax.set_xlim(drawn.min(), drawn.max())
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    axes[0, 2].legend(fontsize=7, ncol=1 if len(names) <= 5 else 2, loc="upper left",
                      bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if title:
        fig.suptitle(title, fontsize=10)
    return finish(fig, out_path)


def advantage_shares(advantages, lam, adv_norm="weighted"):
    """Each component's share of the advantage PPO trains on, ``Rhat`` of Eq. 4.12 as
    ``ppo.weighted_advantage(advantages, lam, adv_norm)`` computes it.

    ``Rhat`` is an affine function of the standardised advantages ``z_i = (A_i - mean) /
    std``: ``Rhat = c_0 + sum_i c_i z_i``. The share of component i is ``|c_i| / sum_j
    |c_j|``, how much one standard deviation of its advantage moves ``Rhat`` relative to the
    others, the coefficients found by least squares (exact, up to round-off, for a batch
    whose ``z_i`` are not collinear). With ``Rhat`` standardised as a whole ("weighted", as
    scalar PPO does) ``c_i`` is proportional to ``lambda_i * std(A_i)``; with each ``A_i``
    standardised first ("component") to ``lambda_i``. A component whose advantage does not
    vary in the batch has share 0. ``advantages[B, N]``, ``lam[N]``; returns ``[N]``."""
    from .ppo import weighted_advantage
    a = np.asarray(advantages, dtype=np.float64)
    rhat = weighted_advantage(a, np.asarray(lam, dtype=np.float64), adv_norm)
    std = a.std(axis=0)
    varies = std > 1e-12 * max(1.0, float(np.abs(a).max()))
    z = (a[:, varies] - a[:, varies].mean(axis=0)) / std[varies]
    coef = np.linalg.lstsq(np.column_stack([z, np.ones(len(a))]), rhat, rcond=None)[0][:-1]
    shares = np.zeros(a.shape[1])
    shares[varies] = np.abs(coef)
    total = shares.sum()
    return shares / total if total > 0 else shares


def plot_bars(names, series, out_path=None, ylabel=None, title=None):
    """Grouped bars: for each of ``names``, one bar per entry of ``series`` (``{label:
    values}``, a value per name each), side by side in the order given. ``ValueError`` for
    a series of another length. The path, or the figure (``finish``)."""
    names = list(names)
    fig, ax = _figure((max(6.5, 0.95 * len(names) + 2.5), 3.4))
    ax = ax[0, 0]
    k = len(series)
    width = 0.8 / max(k, 1)
    x = np.arange(len(names))
    for j, (label, values) in enumerate(series.items()):
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (len(names),):
            raise ValueError(f"series {label!r} has {values.size} values for {len(names)} names")
        ax.bar(x + (j - (k - 1) / 2) * width, values, width, label=label, color=f"C{j}")
    ax.set_xticks(x, names, fontsize=8)
    if ylabel:
        ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    return finish(fig, out_path)
