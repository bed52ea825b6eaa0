"""Aggregate scores over runs with rliable's evaluation protocol, in plain NumPy.

The protocol is that of Agarwal et al., "Deep Reinforcement Learning at the Edge of the
Statistical Precipice", NeurIPS 2021 (the ``rliable`` library). Scores are a 2-D array
(runs x tasks) or a dict task -> 1-D array of per-run scores (run counts may differ).

* ``iqm``: the interquartile mean of all runs of all tasks pooled, the 25% trimmed mean
  (``scipy.stats.trim_mean(scores, 0.25, axis=None)``): sort, drop ``int(0.25 n)`` values
  from each end, average the rest. Robust to outlier runs, less noisy than the median.
* ``mean``: the mean over tasks of each task's mean over runs (rliable's aggregate mean).
* ``stratified_bootstrap_ci``: a statistic and its percentile confidence interval over
  bootstrap replicates that resample runs with replacement within each task (stratified),
  so every replicate keeps every task; rliable's default (``get_interval_estimates``).
* ``probability_of_improvement``: ``P(X > Y) + 0.5 P(X = Y)`` for a run X of one algorithm
  and a run Y of another on the same task, over all pairs of runs (the Mann-Whitney U
  statistic over ``n_x n_y``), averaged over tasks; ``probability_of_improvement_ci``
  adds its CI, resampling X's and Y's runs independently within each task.

These are computed here rather than by importing rliable because rliable 1.2.0 does not
import with pandas 3.x (its dependency ``arch`` 7.2.0 fails at import), and it would bring
scipy, pandas, arch and statsmodels for a few lines of NumPy. Checked against rliable 1.2.0
(with ``pandas<3``): the same IQM, mean and probability of improvement to the last bit, and
CIs within bootstrap noise. Replicates here come from ``np.random.default_rng(seed)``;
rliable's draw from the global ``np.random`` whatever its ``random_state``.
"""
import numpy as np

from ..runs.memory import physical_memory


def _finite(arr, where, item="score"):
    """``arr`` if it is non-empty and finite; else a one-line ValueError naming the value."""
    if arr.size == 0:
        raise ValueError(f"{where} is empty: no {item}s")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{where}: {item} {int(bad[0])} is {float(arr.flat[bad[0]])!r}, "
                         f"scores must be finite")
    return arr


def _column(name, task, values):
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name}: task {task!r} must be a 1-D array of runs, "
                         f"got shape {arr.shape}")
    return _finite(arr, f"{name}: task {task!r}", "run")


def _tasks(scores, name="scores"):
    """``(task names, per-task 1-D arrays)`` of a 2-D array or a dict; ValueError if bad."""
    if isinstance(scores, dict):
        if not scores:
            raise ValueError(f"{name} is an empty dict: no tasks")
        return list(scores), [_column(name, t, v) for t, v in scores.items()]
    arr = np.asarray(scores, dtype=np.float64)
    if arr.ndim != 2 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 2-D array (runs x tasks) or a dict "
                         f"task -> runs, got shape {arr.shape}")
    return list(range(arr.shape[1])), [_column(name, t, arr[:, t]) for t in range(arr.shape[1])]


def _pooled(scores):
    """All runs of all tasks as one finite 1-D array (any array shape, or a dict)."""
    if isinstance(scores, dict):
        return np.concatenate(_tasks(scores)[1])
    return _finite(np.asarray(scores, dtype=np.float64).ravel(), "scores")


def iqm(scores):
    """Interquartile mean of all runs pooled (Agarwal et al. 2021): the mean of the sorted
    scores without ``int(0.25 n)`` of them at each end (no fractional weights at the cuts)."""
    a = _pooled(scores)
    cut = int(0.25 * a.size)
    return float(np.mean(np.partition(a, (cut, a.size - cut - 1))[cut:a.size - cut]))


def mean(scores):
    """Mean over tasks of each task's mean over runs (rliable's ``aggregate_mean``); any
    array is read as runs x tasks (a 1-D array: one task)."""
    if isinstance(scores, dict):
        return float(np.mean([c.mean() for c in _tasks(scores)[1]]))
    _pooled(scores)  # the checks
    return float(np.mean(np.mean(np.asarray(scores, dtype=np.float64), axis=0)))


def _check_bootstrap(reps, confidence):
    if not isinstance(reps, (int, np.integer)) or isinstance(reps, bool) or reps < 1:
        raise ValueError(f"reps must be an integer >= 1, got {reps!r}")
    if not (isinstance(confidence, (int, float, np.number)) and 0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")


def bootstrap_bytes(reps, n_x, n_y=None):
    """About how many bytes a bootstrap of ``reps`` replicates allocates: of one arm's ``n_x``
    runs (the resampling indices and values, 16 bytes a draw), or with ``n_y`` of the
    probability of improvement (also its ``reps n_x n_y`` pairwise comparisons, held a few
    times)."""
    need = 16 * reps * (n_x + (n_y or 0))
    return need + (3 * 8 * reps * n_x * n_y if n_y else 0)


def check_bootstrap_memory(reps, n_x, n_y=None, limit=None):
    """``ValueError`` of one line if that bootstrap would not fit in ``limit`` bytes (default:
    the machine's physical memory), with the largest ``reps`` that would."""
    limit = physical_memory() if limit is None else limit
    need = bootstrap_bytes(reps, n_x, n_y)
    if limit is None or need <= limit:
        return
    fits = max(1, int(reps * limit / need))
    runs = f"{n_x} x {n_y} runs" if n_y else f"{n_x} runs"
    raise ValueError(f"reps {reps} needs about {need / 2 ** 30:.1f} GiB for the bootstrap of "
                     f"{runs}, more than this machine's {limit / 2 ** 30:.1f} GiB; at most "
                     f"about {fits} replicates fit")


def _resample(columns, reps, rng):
    """Per task, ``reps`` resamples of its runs with replacement: ``(reps, n_task)`` each."""
    return [c[rng.integers(0, c.size, size=(reps, c.size))] for c in columns]


def _interval(point, replicates, confidence):
    """``(point, low, high)``: the percentile interval of the replicates (linear
    interpolation, as ``np.percentile`` in rliable's ``arch`` backend)."""
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(replicates, [alpha, 1.0 - alpha])
    return float(point), float(low), float(high)


def stratified_bootstrap_ci(scores, statistic, reps=2000, confidence=0.95, seed=0):
    """``(statistic(scores), low, high)``: a percentile CI from ``reps`` stratified
    bootstrap replicates (Agarwal et al. 2021), each resampling every task's runs
    with replacement. ``statistic`` gets each replicate in the form of ``scores`` (a
    runs x tasks array or a dict) and returns a number; ``seed`` fixes the replicates."""
    names, columns = _tasks(scores)
    _check_bootstrap(reps, confidence)
    check_bootstrap_memory(int(reps), sum(c.size for c in columns))
    samples = _resample(columns, int(reps), np.random.default_rng(seed))
    if isinstance(scores, dict):
        scores = dict(zip(names, columns))
        values = [statistic({t: s[r] for t, s in zip(names, samples)}) for r in range(reps)]
    else:
        scores, stacked = np.stack(columns, axis=-1), np.stack(samples, axis=-1)
        values = [statistic(stacked[r]) for r in range(reps)]  # stacked: (reps, runs, tasks)
    values = np.asarray(values, dtype=np.float64)
    if values.shape != (reps,):
        raise ValueError(f"statistic must return one number, got shape {values.shape[1:]}")
    point = float(statistic(scores))
    bad = np.flatnonzero(~np.isfinite(values))
    if not np.isfinite(point) or bad.size:
        where = "the scores themselves" if not np.isfinite(point) else f"replicate {bad[0]}"
        got = point if not np.isfinite(point) else float(values[bad[0]])
        raise ValueError(f"statistic returned {got!r} on {where}; it must return a finite "
                         "number for every resample of the runs")
    return _interval(point, values, confidence)


def _paired_tasks(x, y):
    """The per-task runs of ``x`` and ``y``, which must have the same tasks."""
    x_names, x_cols = _tasks(x, "x")
    y_names, y_cols = _tasks(y, "y")
    if isinstance(x, dict) != isinstance(y, dict) or x_names != y_names:
        raise ValueError(f"x and y must have the same tasks, got x: {x_names} and "
                         f"y: {y_names}")
    return x_cols, y_cols


def _improvement(x, y):
    """``P(X > Y) + 0.5 P(X = Y)`` over all pairs of the last axes' runs (U / (n_x n_y))."""
    greater = np.sum(x[..., :, None] > y[..., None, :], axis=(-2, -1))
    ties = np.sum(x[..., :, None] == y[..., None, :], axis=(-2, -1))
    return (greater + 0.5 * ties) / (x.shape[-1] * y.shape[-1])


def probability_of_improvement(x, y):
    """Probability that a run of X scores above a run of Y on the same task, ties counting
    half, averaged over tasks (Agarwal et al. 2021; rliable's Mann-Whitney form)."""
    x_cols, y_cols = _paired_tasks(x, y)
    return float(np.mean([_improvement(a, b) for a, b in zip(x_cols, y_cols)]))


def probability_of_improvement_ci(x, y, reps=2000, confidence=0.95, seed=0):
    """``(P(X > Y), low, high)``: its percentile CI over ``reps`` replicates that resample
    X's runs and Y's runs independently within each task. Memory: ``reps n_x n_y`` bools."""
    x_cols, y_cols = _paired_tasks(x, y)
    _check_bootstrap(reps, confidence)
    for a, b in zip(x_cols, y_cols):
        check_bootstrap_memory(int(reps), a.size, b.size)
    rng = np.random.default_rng(seed)
    xs, ys = _resample(x_cols, int(reps), rng), _resample(y_cols, int(reps), rng)
    per_task = np.array([_improvement(a, b) for a, b in zip(xs, ys)])  # (tasks, reps)
    return _interval(probability_of_improvement(x, y), per_task.mean(axis=0), confidence)


def _iqm_along_runs(a):
    """The IQM over axis -2 (runs) of ``a``, for every entry of the other axes."""
    n = a.shape[-2]
    cut = int(0.25 * n)
    return np.sort(a, axis=-2)[..., cut:n - cut, :].mean(axis=-2)


def iqm_curve_ci(curves, reps=1000, confidence=0.95, seed=0):
    """Per point of a learning curve, the IQM over runs and its percentile interval from
    ``reps`` bootstrap replicates of the runs (one task: the replicates resample whole
    curves, so a run stays one run along its curve, as rliable's IQM curves). ``curves``:
    ``(runs, points)``, finite. Returns ``(iqm, low, high)``, each ``(points,)``."""
    c = np.asarray(curves, dtype=np.float64)
    if c.ndim != 2 or c.size == 0:
        raise ValueError(f"curves must be a non-empty (runs, points) array, got shape {c.shape}")
    _finite(c.ravel(), "curves")
    _check_bootstrap(reps, confidence)
    idx = np.random.default_rng(seed).integers(0, c.shape[0], size=(int(reps), c.shape[0]))
    replicates = _iqm_along_runs(c[idx])  # (reps, points)
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(replicates, [alpha, 1.0 - alpha], axis=0)
    return _iqm_along_runs(c[None])[0], low, high


# --------------------------------------------------------------------------- exact tests

#: Above this many ways of splitting the pooled runs, ``permutation_test`` refuses to enumerate.
MAX_SPLITS = 2_000_000


def _two_samples(x, y):
    x = _finite(np.asarray(x, dtype=np.float64).ravel(), "x", "run")
    y = _finite(np.asarray(y, dtype=np.float64).ravel(), "y", "run")
    return x, y


def midranks(values):
    """The ranks of ``values`` from 1, ties sharing the mean of their ranks."""
    order = np.argsort(values, kind="stable")
    ranks = np.empty(values.size)
    sorted_values = values[order]
    i = 0
    while i < values.size:
        j = i
        while j + 1 < values.size and sorted_values[j + 1] == sorted_values[i]:
            j += 1
        ranks[order[i:j + 1]] = (i + j) / 2.0 + 1.0
        i = j + 1
    return ranks


def mann_whitney_exact(x, y):
    """``(U, p)``: the Mann-Whitney U of ``x`` against ``y`` (pairs where an x is above a y,
    ties counting half: ``U / (n_x n_y)`` is the probability of improvement) and its exact
    two-sided p-value, the share of the ``C(n_x + n_y, n_x)`` equally likely splits of the
    pooled runs whose U is at least as far from ``n_x n_y / 2`` as the observed one.

    Exact at any size, ties included: the distribution is the permutation distribution of the
    rank sum given the tie pattern, counted by dynamic programming over doubled midranks
    (integers), so it holds for the handful of seeds a comparison has. Without ties it is
    ``scipy.stats.mannwhitneyu(x, y, method="exact")``'s p."""
    x, y = _two_samples(x, y)
    n, m = x.size, y.size
    ranks2 = np.rint(2 * midranks(np.concatenate([x, y]))).astype(np.int64)  # doubled
    total = int(ranks2.sum())
    # ways[k][s]: how many k-subsets of the pooled runs have doubled rank sum s
    ways = np.zeros((n + 1, total + 1), dtype=object)
    ways[0][0] = 1
    for r in ranks2:
        ways[1:, r:] = ways[1:, r:] + ways[:-1, :total + 1 - r]
    counts = ways[n]
    sums2 = np.arange(total + 1)
    u2 = sums2 - n * (n + 1)  # doubled U = 2 R - n (n + 1)
    observed2 = int(ranks2[:n].sum()) - n * (n + 1)
    centre2 = n * m  # doubled n m / 2
    extreme = np.abs(u2 - centre2) >= abs(observed2 - centre2)
    p = sum(counts[extreme]) / sum(counts)
    return observed2 / 2.0, float(min(1.0, p))


def permutation_test(x, y):
    """``(d, p)``: the difference of means ``mean(x) - mean(y)`` and its exact two-sided
    permutation p-value, the share of the equally likely splits of the pooled runs into
    groups of ``n_x`` and ``n_y`` whose difference is at least as large in size (every split
    enumerated; ``ValueError`` above ``MAX_SPLITS`` of them). Two-sided as ``P(|D| >= |d|)``,
    where ``scipy.stats.permutation_test`` doubles the smaller one-sided p; the two agree when
    the groups have one size."""
    from itertools import combinations
    from math import comb
    x, y = _two_samples(x, y)
    n, m = x.size, y.size
    if comb(n + m, n) > MAX_SPLITS:
        raise ValueError(f"{comb(n + m, n):,} splits of {n} + {m} runs; the exact test "
                         f"enumerates at most {MAX_SPLITS:,}")
    pooled = np.concatenate([x, y])
    idx = np.array(list(combinations(range(n + m), n)), dtype=np.int64)
    first = pooled[idx].sum(axis=1)
    diffs = first / n - (pooled.sum() - first) / m
    observed = x.mean() - y.mean()
    p = np.mean(np.abs(diffs) >= abs(observed) - 1e-12 * max(1.0, abs(observed)))
    return float(observed), float(p)


def separation(x, y):
    """``"x above"`` when every run of ``x`` is above every run of ``y``, ``"y above"`` for the
    reverse, else None: the case where a bootstrap interval of the probability of
    improvement collapses to one point and says nothing of its uncertainty."""
    x, y = _two_samples(x, y)
    if x.min() > y.max():
        return "x above"
    if y.min() > x.max():
        return "y above"
    return None
