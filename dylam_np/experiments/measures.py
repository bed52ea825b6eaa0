"""What an experiment measures of a run, exact from its rows: the goal score and Move return
(soccer, ``summarise_run``), the first step at which the 100-episode mean reaches a target, the
final and peak means and the success rate (``episode_facts``, ``summarise_lunar_run``), the
policy loss's variance over the run and within windows (Figs. 18b and 19b,
``policy_loss_variance``), and a mean with its standard error over seeds (``mean_stderr``)."""
import math

import numpy as np

from ..runs.run_dir import LOSSES, METRICS, read_table, success_column
from ..runs.smoothing import episode_return, rolling_std, running_mean


SUCCESS_TARGETS = (0.5, 0.7, 0.9)
"""The success rates (landing rate, goal score) whose first reach ``episode_facts`` records."""


def episode_facts(metrics, window=100, targets=(), success_targets=SUCCESS_TARGETS):
    """What a text quotes about a run, from its per-episode ``metrics`` (``load_csv``), exact:
    the ``window``-episode mean return (``runs.smoothing.episode_return``) at its last episode and at
    its peak, the first step at which it reaches each of ``targets`` (``first_reach``), and
    the final success rate (landing, or the soccer task's goal score) and its mean over
    every episode (``auc_success``), each component's final ``window``-episode mean return
    (``final_components``), the first step at which the success rate reaches each of
    ``success_targets`` (``first_success``), and ``auc_return``, the mean return over every episode (the area
    under the per-episode learning curve, per episode: how much was earned while learning).
    The peak and the first steps count from the first full window (NaN and None before
    one); the benchmarks read their tables from here too."""
    steps = metrics["step"]
    every = episode_return(metrics)
    ret = running_mean(every, window)
    full = np.arange(len(ret)) >= window - 1
    peak = int(np.argmax(np.where(full, ret, -np.inf))) if full.any() else None
    out = {"window": window, "episodes": int(steps.size),
           "last_step": int(steps[-1]) if steps.size else 0,
           "final_return": float(ret[-1]) if ret.size else float("nan"),
           "peak_return": float(ret[peak]) if peak is not None else float("nan"),
           "peak_step": int(steps[peak]) if peak is not None else None,
           "auc_return": float(np.mean(every)) if every.size else float("nan"),
           "first_reach": {}}
    for t in targets:
        hit = np.flatnonzero(full & (ret >= t))
        out["first_reach"][f"{t:g}"] = int(steps[hit[0]]) if hit.size else None
    key = success_column(metrics)
    if key:
        out["success_key"] = key
        out["final_success"] = float(running_mean(metrics[key], window)[-1])
        out["auc_success"] = float(np.mean(metrics[key]))
        rate = running_mean(metrics[key], window)
        out["first_success"] = {}
        for t in success_targets:
            hit = np.flatnonzero(full & (rate >= t))
            out["first_success"][f"{t:g}"] = int(steps[hit[0]]) if hit.size else None
    out["final_components"] = {k[len("return_"):]: float(running_mean(v, window)[-1])
                               for k, v in metrics.items() if k.startswith("return_")}
    return out


def actor_loss_series(run_dir):
    """``(steps, policy loss)`` of a run's iterations that made a gradient step: DDPG's
    ``actor_loss`` (Eq. 4.11) or PPO's ``policy_loss`` (Eq. 4.13)."""
    losses = read_table(run_dir, LOSSES)
    if losses is None:
        return np.empty(0), np.empty(0)
    column = losses["actor_loss"] if "actor_loss" in losses else losses["policy_loss"]
    keep = np.isfinite(column)
    return losses["step"][keep], column[keep]


def policy_loss_variance(dirs, window):
    """Per run: ``(variance over the whole run, mean variance within windows)`` of the
    actor loss after the warm-up; NaN where a run has too few iterations."""
    out = []
    for d in dirs:
        _, loss = actor_loss_series(d)
        whole = float(np.var(loss, ddof=1)) if loss.size > 1 else np.nan
        rolling = rolling_std(loss, window)
        out.append((whole, float(np.mean(rolling ** 2)) if rolling.size else np.nan))
    return np.array(out, dtype=np.float64).reshape(-1, 2)


def summary_window_std(dirs, column="actor_loss_rolling_std"):
    """The policy loss's standard deviation in ``loss_window``-iteration windows of a group of
    shipped summaries: the root of the mean, over the runs and their summary steps, of the
    rolling variance (``losses.csv``'s ``<loss>_rolling_std``, ``run_summary``); ``column``
    ``policy_loss_rolling_std`` for PPO. Each run: ``summary_window_std([d])``."""
    per_run = [np.nanmean(read_table(d, LOSSES)[column] ** 2) for d in dirs]
    return float(np.sqrt(np.mean(per_run)))


GOAL_WINDOW = 100
"""Episodes averaged by the goal score and the Move return (the thesis's running mean)."""


def summarise_run(run_dir, window=GOAL_WINDOW):
    """Goal score and Move return of a run: means over its last ``window`` episodes
    (NaN without episodes), with the episode count and the last logged step.
    ``runs.run_format.DamagedRunFile`` if its config.json or metrics.csv is damaged, or has no goal
    or Move column (not a soccer run)."""
    m = read_table(run_dir, METRICS, required=("goal", "return_Move"))
    if m is None:
        return {"goal": math.nan, "move": math.nan, "episodes": 0, "step": 0}
    n = m["step"].size
    last = slice(max(0, n - window), n)
    return {"goal": float(np.mean(m["goal"][last])) if n else math.nan,
            "move": float(np.mean(m["return_Move"][last])) if n else math.nan,
            "episodes": int(n), "step": int(m["step"][-1]) if n else 0}


def summarise_lunar_run(run_dir, window=GOAL_WINDOW, target=200.0):
    """What a Lunar Lander sweep reports of a run, exact from its per-episode rows
    (``experiments.measures.episode_facts``): the first step at which the ``window``-episode mean
    original return reaches ``target`` (None if never), the final mean return and landing
    rate (NaN for an environment that reports no landing, as MO-Gymnasium's), with the
    episode count and the last logged step. ``runs.run_format.DamagedRunFile`` if its files are
    damaged."""
    m = read_table(run_dir, METRICS, required=("original_return",))
    if m is None or m["step"].size == 0:
        return {"first": None, "final": math.nan, "landed": math.nan, "episodes": 0, "step": 0}
    f = episode_facts(m, window, (target,))
    return {"first": f["first_reach"][f"{target:g}"], "final": f["final_return"],
            "landed": f.get("final_success", math.nan), "episodes": f["episodes"],
            "step": f["last_step"]}


def mean_stderr(values):
    """Mean and standard error (std with ddof=1 over sqrt(n)) of the finite values; the
    error is NaN for fewer than two."""
    x = np.asarray([v for v in values if np.isfinite(v)], dtype=np.float64)
    if x.size == 0:
        return math.nan, math.nan
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size)) if x.size > 1 else math.nan
