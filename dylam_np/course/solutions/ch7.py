"""Chapter 7's exercises, solved as a student would write them: plain NumPy, a few
lines each, without the library's speed-ups, so that a notebook can show one in a folded
block (``source``). ``SOLUTIONS`` maps each checker's name to its solution."""
import numpy as np


SOLUTIONS = {}


# ---- ch7 exercises

def interquartile_mean(scores):
    """The mean of the middle half: sort, drop ``int(0.25 n)`` scores at each end, average."""
    s = np.sort(scores)  # a sorted copy: the caller's array keeps its order
    cut = int(0.25 * len(s))
    return s[cut:len(s) - cut].mean()


def iqm_bootstrap_ci(scores, reps, confidence, seed):
    """The IQM of all tasks' runs pooled, with a percentile interval from ``reps``
    stratified bootstrap replicates: each resamples every task's runs within the task."""
    rng = np.random.default_rng(seed)
    tasks = [np.asarray(runs, dtype=float) for runs in scores.values()]
    # per task, in order: row r of `resampled` is that task's runs drawn for replicate r
    resampled = [runs[rng.integers(0, len(runs), size=(reps, len(runs)))] for runs in tasks]
    replicates = [interquartile_mean(np.concatenate([task[r] for task in resampled]))
                  for r in range(reps)]
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(replicates, [alpha, 1.0 - alpha])
    return interquartile_mean(np.concatenate(tasks)), low, high


def probability_of_improvement(x, y):
    """``P(X > Y) + P(X = Y) / 2`` over every pair of a run of X and a run of Y."""
    higher = x[:, None] > y[None, :]  # [n_x, n_y]: every pair
    tied = x[:, None] == y[None, :]
    return higher.mean() + 0.5 * tied.mean()


SOLUTIONS.update({
    "check_iqm": interquartile_mean,
    "check_iqm_bootstrap_ci": iqm_bootstrap_ci,
    "check_probability_of_improvement": probability_of_improvement,
})


# ---- ch7 exercises (round 2)
# Chapter 7's two rivals of DyLam: Dynamic Weight Average and one step of the Lagrange
# multipliers, from what dylam_np/weighting/lagrangian.py's classes read.

def dwa_weights(returns, r_min, r_max, temperature, delta):
    """Dynamic Weight Average: the ratio of each component's loss (its inverse score, floored
    at ``delta``) in the recent window to the earlier one, through a softmax at ``temperature``."""
    E = len(returns) // 2
    earlier, recent = returns[:E].mean(axis=0), returns[E:].mean(axis=0)
    loss_earlier = np.maximum(np.clip((r_max - earlier) / (r_max - r_min), 0.0, 1.0), delta)
    loss_recent = np.maximum(np.clip((r_max - recent) / (r_max - r_min), 0.0, 1.0), delta)
    z = loss_recent / loss_earlier / temperature
    e = np.exp(z - z.max())  # minus the largest: exp of 2000 would overflow
    return e / e.sum()


def lagrangian_update(mu, mean_return, r_min, r_max, lr):
    """One step of projected gradient ascent on each component's shortfall from ``R_max``,
    in units of its range; the weights are the multipliers normalised to sum 1."""
    shortfall = (r_max - mean_return) / (r_max - r_min)
    mu = np.maximum(0.0, mu + lr * shortfall)  # a new array: the caller's mu is left alone
    total = mu.sum()
    weights = mu / total if total > 0 else np.full(len(mu), 1.0 / len(mu))
    return mu, weights


SOLUTIONS.update({
    "check_dwa_weights": dwa_weights,
    "check_lagrangian_update": lagrangian_update,
})


