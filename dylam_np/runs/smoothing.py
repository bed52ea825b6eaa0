"""How a run's per-episode rows become curves: the running mean that every learning curve in
the thesis smooths with (100 episodes), the rolling standard deviation of Figs. 18b and 19b,
the episode return a curve shows, and the sampling of a run's curve on a common grid of steps
(``on_grid``), so that runs of different lengths can be averaged. A NaN in a column is a
missing value: each function leaves it out (before a run's first value, after its last, and
in gaps)."""
import numpy as np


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
