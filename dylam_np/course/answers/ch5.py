"""Worked answers to Chapter 5's exercises on reading results ("Exercises: reading results").

Each function prints the numbers its answer quotes and asserts the answer's claims. Run them
after trying the exercise: they give the answer away.
"""
import json

import numpy as np

from ..ch5 import DATA, facts_first_reach, median_step, phase_weights
from ...runs.run_dir import load_csv


def exercise_1(draws=100_000, seed=0):
    """Two seeds of two: how often a coin does it, and how uncertain a standard deviation
    (hence a standard error) estimated from two or three seeds is."""
    sweep = {n: 0.5 ** n for n in (2, 3, 5, 10)}
    print("arm A beats an equally good arm B on every one of n seeds with probability "
          + ", ".join(f"{p:.3f} (n = {n})" for n, p in sweep.items()))
    rng = np.random.default_rng(seed)
    spread = {}
    for n in (2, 3, 10):   # the sample standard deviation of n normal draws, true value 1
        s = rng.standard_normal((draws, n)).std(axis=1, ddof=1)
        spread[n] = np.quantile(s, [0.1, 0.9])
        print(f"a standard deviation estimated from {n:2} seeds is below {spread[n][0]:.2f} of "
              f"the true one one time in ten, above {spread[n][1]:.2f} one time in ten")
    assert sweep[2] == 0.25 and sweep[5] < 0.05 < sweep[3]   # five seeds before 5% is reached
    assert spread[3][1] / spread[3][0] > 4 > spread[10][1] / spread[10][0]
    return sweep, spread


def exercise_2():
    """The three settings crossed, and the one pair of shipped arms that differ in one setting
    alone: ``ppo_lunar_default`` (tau 0.995) and ``ppo_lunar_main`` (tau 0)."""
    configs = 2 ** 3
    print(f"crossing three on/off settings: {configs} configurations per seed, "
          f"{configs * 5 * 1_000_000 / 1e6:.0f}M environment steps on five seeds of 1M steps")
    arms = {"tau = 0.995": "ppo_lunar_default", "tau = 0 (the preset)": "ppo_lunar_main"}
    dirs = {label: [DATA / group / f"dylam__{s}" for s in range(1, 6)]
            for label, group in arms.items()}
    a, b = ([json.load(open(d / "config.json")) for d in dirs[label]] for label in arms)
    differ = {k for x, y in zip(a, b) for k in x if x[k] != y.get(k)}
    assert differ == {"tau"}, differ                 # one lever, on the same five seeds
    firsts = {label: facts_first_reach(d) for label, d in dirs.items()}
    for label, f in firsts.items():
        print(f"{label:20} seeds 1-5 reach 200 (from every episode) in "
              f"{sum(x is not None for x in f)}/5, median first step {median_step(f):,.0f}")
    assert [sum(x is not None for x in f) for f in firsts.values()] == [4, 5]
    return firsts


def exercise_3():
    """What DyLam's weights are early in a run, against the mean over the run that Fig. 17's
    static arm uses: the early learner sees another objective."""
    runs = [DATA / "ppo_lunar" / f"dylam__{s}" for s in (1, 2, 3)]
    weights = [load_csv(d / "weights.csv") for d in runs]
    names = [k[len("lambda_"):] for k in weights[0] if k.startswith("lambda_")]
    early = np.mean([phase_weights(w, names, 0.02, 0.2) for w in weights], axis=0)
    static = np.array(json.load(open(DATA / "ppo_lunar" / "static_mean__1" / "config.json"))
                      ["weights"])
    print(f"{'component':10} {'DyLam, 2-20% of the run':>24} {'static mean weights':>20}")
    for c, e, s in zip(names, early, static):
        print(f"{c:10} {e:24.3f} {s:20.3f}")
    gap = np.abs(early - static)
    print(f"largest difference: {names[int(np.argmax(gap))]}, {gap.max():.3f}")
    assert gap.max() > 0.05 and early[names.index("Speed_X")] > 3 * static[names.index("Speed_X")]
    return early, static


def exercise_4():
    """Which of DyLam's weights rise and fall over Fig. 16's three runs, and why a weight can
    rise while its component's return improves: Eq. 4.7 shares out what the annulled
    components give up. Early and late are the first and last fifth of the summary steps."""
    from envs.lunar_lander_strat import REWARD_NAMES, REWARD_RANGES

    r_max = dict(zip(REWARD_NAMES, np.asarray(REWARD_RANGES)[:, 1]))
    out = {}
    for seed in (1, 2, 3):
        run = DATA / "ppo_lunar" / f"dylam__{seed}"
        weights, metrics = load_csv(run / "weights.csv"), load_csv(run / "metrics.csv")
        names = [k[len("lambda_"):] for k in weights if k.startswith("lambda_")]
        change = phase_weights(weights, names, 0.8, 1.0) - phase_weights(weights, names, 0.0, 0.2)
        n = len(metrics["step"])
        x_early = metrics["return_X"][:int(0.2 * n)].mean()
        x_late = metrics["return_X"][int(0.8 * n):].mean()
        speed = {c: metrics[f"return_{c}"][int(0.8 * n):].mean() for c in ("Speed_X", "Speed_Y")}
        rises, falls = names[int(np.argmax(change))], names[int(np.argmin(change))]
        print(f"seed {seed}: rises most {rises} ({change.max():+.3f}), falls most {falls} "
              f"({change.min():+.3f}); X's return {x_early:.2f} early, {x_late:.2f} late; late "
              + ", ".join(f"{c} return {v:.2f} against R_max {r_max[c]:g}" for c, v in speed.items())
              + f"; late weight of the two speeds {phase_weights(weights, ['Speed_X', 'Speed_Y'], 0.8, 1.0).sum():.3f}")
        assert falls in ("Speed_X", "Speed_Y", "Angle") and x_late > x_early
        assert all(v > r_max[c] for c, v in speed.items())
        out[seed] = (rises, falls, change)
    assert out[2][0] == out[3][0] == "X" and out[1][0] == "Land"
    return out
