"""Chapter 7's exercises: the IQM, its bootstrap interval, the probability of improvement, DWA's weights and the Lagrange multipliers' update.

Each ``check_*`` runs the student's function and the library's on the same seeded inputs
(``checking.py`` says how); ``REFERENCES`` maps each to the library code it compares with."""
import copy
import warnings

import numpy as np

from .checking import (REFERENCES, ExerciseError, call_checked, compare_outputs, run_cases,
                       slip_hint)

from ...experiments import stats as _stats
from ...weighting import DynamicWeightAverage as _DWA, LagrangianWeights as _Lagrangian


# ---- ch7 exercises
# The statistics of Chapter 7 (Agarwal et al., NeurIPS 2021), written by the student and
# compared with dylam_np.experiments.stats: the interquartile mean, its stratified bootstrap interval and
# the probability of improvement.

REFERENCES.update({
    "check_iqm": lambda scores: _stats.iqm(scores),
    "check_iqm_bootstrap_ci": lambda scores, reps, confidence, seed: _stats.stratified_bootstrap_ci(
        scores, _stats.iqm, reps, confidence, seed),
    "check_probability_of_improvement": lambda x, y: _stats.probability_of_improvement(
        x[:, None], y[:, None]),
})


def check_iqm(fn, seed=0):
    """``fn(scores) -> iqm``: the interquartile mean of a 1-D array of runs' scores.

    Sort the ``n`` scores, drop ``int(0.25 n)`` of them at each end (none for ``n < 4``: no
    fractional weights at the cuts), and return the mean of the rest (``experiments.stats.iqm``).
    """
    rng = np.random.default_rng(seed)
    failed = rng.normal(225.0, 7.0, 10)
    failed[rng.integers(10)] = 60.0  # one failed seed, as in Chapter 7's made-up arm A
    cases = [("10 runs, one failed seed", failed)]
    for n in (1, 2, 3, 4, 5, 7, 8, 11):
        cases.append((f"{n} run{'s' * (n > 1)}, cut {int(0.25 * n)} at each end",
                      rng.normal(0.0, 50.0, n)))
    cases.append(("12 goal scores with ties", rng.integers(-2, 3, 12) / 2.0))
    wild = rng.normal(0.0, 1.0, 9)
    wild[[1, 6]] = -1e6, 1e6  # an outlier at each end, neither at the end of the array
    cases.append(("9 runs, an outlier at each end", wild))
    cases.append(("100 runs", rng.standard_normal(100)))
    cases = [(label, {"scores": scores}) for label, scores in cases]
    return run_cases("check_iqm", fn, cases, REFERENCES["check_iqm"], ("iqm",))


def _pooled_bootstrap_iqm(scores, reps, confidence, seed):
    """The non-stratified version of ``stratified_bootstrap_ci``'s IQM interval: resampling
    all runs of all tasks pooled (what a student without the strata computes), to name it."""
    runs = np.concatenate([np.asarray(v, dtype=np.float64) for v in scores.values()])
    idx = np.random.default_rng(seed).integers(0, runs.size, size=(reps, runs.size))
    replicates = [_stats.iqm(runs[row]) for row in idx]
    alpha = (1.0 - confidence) / 2.0
    return (_stats.iqm(runs), *np.quantile(replicates, [alpha, 1.0 - alpha]))


def _bootstrap_variant(scores, reps, confidence, seed, statistic=None, point_statistic=None,
                       levels=None, normal_ddof=None, reseeded=False):
    """The IQM interval of ``stratified_bootstrap_ci`` drawn as the exercise says, with one of
    the classic slips made, to name it: another ``statistic`` (for the replicates, and
    ``point_statistic`` for the point), quantiles at other ``levels``, a normal interval from the
    replicates' std with ``normal_ddof``, or a generator ``reseeded`` for every replicate."""
    from statistics import NormalDist
    statistic = _stats.iqm if statistic is None else statistic
    point_statistic = statistic if point_statistic is None else point_statistic
    tasks = [np.asarray(v, dtype=np.float64) for v in scores.values()]
    if reseeded:
        rows = []
        for _ in range(reps):
            rng = np.random.default_rng(seed)
            rows.append(np.concatenate([t[rng.integers(0, t.size, t.size)] for t in tasks]))
    else:
        rng = np.random.default_rng(seed)
        drawn = [t[rng.integers(0, t.size, size=(reps, t.size))] for t in tasks]
        rows = [np.concatenate([d[r] for d in drawn]) for r in range(reps)]
    replicates = [statistic(row) for row in rows]
    point = point_statistic(np.concatenate(tasks))
    if normal_ddof is not None:
        if reps <= normal_ddof:
            return None
        half = NormalDist().inv_cdf(0.5 + confidence / 2.0) * np.std(replicates, ddof=normal_ddof)
        return point, point - half, point + half
    alpha = (1.0 - confidence) / 2.0
    return (point, *np.quantile(replicates, [alpha, 1.0 - alpha] if levels is None else levels))


def _bootstrap_slips(args):
    """``[(outputs, what)]``: the classic slips of the bootstrap exercise on ``args``."""
    scores, reps, c, seed = args["scores"], args["reps"], args["confidence"], args["seed"]
    slips = []
    if len(scores) > 1:  # with one task, pooled and stratified are the same draws
        slips.append((_pooled_bootstrap_iqm(scores, reps, c, seed),
                      "your replicates resample all tasks' runs pooled, so a replicate can miss "
                      "a task: resample each task's runs within the task, stratified"))
    mean = ("the mean where the IQM goes: the point and every replicate are interquartile "
            "means of the pooled runs (the statistic Chapter 7 chose because one failed seed "
            "moves it little)")
    slips += [(_bootstrap_variant(scores, reps, c, seed, statistic=np.mean), mean),
              (_bootstrap_variant(scores, reps, c, seed, statistic=np.mean,
                                  point_statistic=_stats.iqm), mean),
              (_bootstrap_variant(scores, reps, c, seed, levels=[1.0 - c, c]),
               f"your interval is the {2 * c - 1:.0%} one, cut at 1 - confidence and "
               "confidence, so each tail holds 1 - confidence: a percentile level off; the two "
               "tails share it, take the quantiles at a = (1 - confidence) / 2 and 1 - a")]
    for other in (0.5, 0.8, 0.9, 0.95, 0.99):
        if other != c:
            slips.append((_bootstrap_variant(scores, reps, other, seed),
                          f"your interval is the {other:.0%} one, the case asks for {c:.0%}: "
                          "a percentile level off; the levels come from the confidence given"))
    for ddof in (0, 1):
        slips.append((_bootstrap_variant(scores, reps, c, seed, normal_ddof=ddof),
                      f"a normal-approximation interval, iqm +- z std(replicates) with "
                      f"ddof={ddof}: the exercise's interval is the percentile one, quantiles of "
                      "the replicates themselves, with no std and so no ddof to choose"))
    slips.append((_bootstrap_variant(scores, reps, c, seed, reseeded=True),
                  "every replicate is the same resample: a generator seeded anew for each "
                  "replicate draws the same indices each time; seed one generator once, "
                  "before the replicates"))
    return [(out, what) for out, what in slips if out is not None]


def _bootstrap_hint(message, args, got):
    """What a wrong interval most likely means, to add to the checker's message: the classic
    slip it matches (``_bootstrap_slips``), an interval of width 0, or the replicates drawn
    or cut otherwise."""
    names = ("iqm", "low", "high")
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expected = REFERENCES["check_iqm_bootstrap_ci"](*copy.deepcopy(list(args.values())))
        hint = slip_hint(names, expected, got, _bootstrap_slips(copy.deepcopy(args)))
    if hint:
        return hint
    try:
        low, high = float(got[1]), float(got[2])
    except (TypeError, ValueError, IndexError):
        return ""
    if low == high and expected[1] != expected[2]:
        return (" (low equals high: every replicate is the same resample; draw new indices for "
                "each replicate from one generator seeded once, not a generator re-seeded or one "
                "draw reused per replicate)")
    if ": low " in message or ": high " in message:  # the point is right, the interval not
        return (" (take the quantiles at a = (1 - confidence) / 2 and 1 - a, and draw the "
                "replicates as the exercise says: one rng = np.random.default_rng(seed), then "
                "for each task in order one rng.integers(0, n_task, size=(reps, n_task)))")
    return ""


def check_iqm_bootstrap_ci(fn, seed=0):
    """``fn(scores, reps, confidence, seed) -> (iqm, low, high)``: the IQM of every task's
    runs pooled, and its percentile interval from ``reps`` stratified bootstrap replicates.

    ``scores``: a dict task -> 1-D array of runs' scores (run counts may differ). With
    ``rng = np.random.default_rng(seed)``, for each task in the dict's order draw
    ``idx = rng.integers(0, n_task, size=(reps, n_task))``: row ``r`` resamples that task's
    runs with replacement, within the task (stratified). Replicate ``r`` is the IQM of all
    tasks' row-``r`` resamples pooled; ``low, high = np.quantile(replicates, [a, 1 - a])``
    with ``a = (1 - confidence) / 2``. Drawn this way the interval is
    ``experiments.stats.stratified_bootstrap_ci(scores, stats.iqm, reps, confidence, seed)``'s, to the
    last digits, so the check can be exact.
    """
    check = "check_iqm_bootstrap_ci"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    arm_a = np.array([230, 225, 240, 218, 235, 228, 221, 60, 233, 226.0])  # Chapter 7's arm A
    cases = [("one task, Chapter 7's arm A", {"lunar": arm_a}, 2000, 0.95, 0),
             ("two tasks of 10 and 5 runs on different scales",
              {"lunar": rng.normal(200.0, 30.0, 10), "soccer": rng.uniform(0.3, 0.8, 5)},
              500, 0.95, 1),
             ("three tasks of 4, 7 and 3 runs",
              {f"task{k}": rng.normal(10.0 * k, 1.0 + k, n) for k, n in enumerate((4, 7, 3))},
              400, 0.9, 2),
             ("two tasks of one run each: every replicate is the data",
              {"a": rng.normal(size=1), "b": rng.normal(size=1)}, 50, 0.95, 3),
             ("one replicate", {"a": rng.normal(size=6), "b": rng.normal(size=4)}, 1, 0.95, 4),
             ("confidence 0.5", {"a": rng.normal(size=8), "b": rng.normal(size=8)}, 300, 0.5, 5),
             ("goal scores with ties", {"a": rng.integers(0, 3, 9) / 2.0,
                                        "b": rng.integers(0, 3, 6) / 2.0}, 300, 0.95, 6)]
    for k, (label, scores, reps, confidence, draw_seed) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases)} ({label})"
        args = {"scores": scores, "reps": reps, "confidence": confidence, "seed": draw_seed}
        kept = copy.deepcopy(args)
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        got = call_checked(where, fn, args)
        for task, runs in scores.items():  # the arrays inside the dict, which call_checked skips
            if not np.array_equal(runs, kept["scores"][task]):
                raise ExerciseError(f"{where}: your code changed its input scores[{task!r}]; "
                                    "work on a copy (x = x.copy()) or build new arrays")
        try:
            compare_outputs(where, ("iqm", "low", "high"), expected, got)
        except ExerciseError as err:
            raise ExerciseError(str(err) + _bootstrap_hint(str(err), kept, got)) from None
    return f"{check}: passed on {len(cases)} random cases"


def check_probability_of_improvement(fn, seed=0):
    """``fn(x, y) -> p``: the probability that a run of arm X scores above a run of arm Y.

    ``x (n_x,)`` and ``y (n_y,)`` are the runs' scores (the counts may differ). Over all
    ``n_x n_y`` pairs of a run of X and a run of Y, ``p`` is the share in which X's run is
    higher, a tie counting one half (the Mann-Whitney U over ``n_x n_y``,
    ``experiments.stats.probability_of_improvement``).
    """
    rng = np.random.default_rng(seed)
    cases = [("10 runs each, no ties", rng.normal(220.0, 20.0, 10), rng.normal(210.0, 10.0, 10)),
             ("goal scores in steps of 0.25: ties", rng.integers(0, 5, 8) / 4.0,
              rng.integers(0, 5, 8) / 4.0),
             ("3 runs against 7", rng.normal(1.0, 1.0, 3), rng.normal(0.0, 1.0, 7)),
             ("one run each", rng.normal(size=1), rng.normal(size=1)),
             ("every run of X above every run of Y", rng.uniform(2.0, 3.0, 5),
              rng.uniform(0.0, 1.0, 6)),
             ("every run the same score: all ties", np.full(4, 0.98), np.full(5, 0.98)),
             ("5 runs against 5, many ties", rng.integers(0, 3, 5) * 1.0,
              rng.integers(0, 3, 5) * 1.0)]
    cases = [(label, {"x": x, "y": y}) for label, x, y in cases]
    return run_cases("check_probability_of_improvement", fn, cases,
                     REFERENCES["check_probability_of_improvement"], ("p",),
                     slips=_improvement_slips)


def _improvement_slips(x, y):
    """``[(p, what)]``: the classic slips of the probability of improvement on ``x``, ``y``."""
    higher, tied = x[:, None] > y[None, :], x[:, None] == y[None, :]
    slips = [(higher.mean(), "a tie counted as a loss for X: a tie counts one half"),
             ((higher | tied).mean(), "a tie counted as a win for X: a tie counts one half")]
    if len(x) == len(y):
        slips.append((np.mean(x > y) + 0.5 * np.mean(x == y),
                      "the runs treated as paired: you compare run i of X with run i of Y only, "
                      "but two arms' seeds are independent runs, not pairs; compare every run "
                      "of X with every run of Y, all n_x n_y pairs"))
        slips.append((np.mean(x > y), "the runs treated as paired: you compare run i of X with "
                      "run i of Y only, but two arms' seeds are independent runs, not pairs; "
                      "compare every run of X with every run of Y, all n_x n_y pairs"))
    return slips
# ---- ch7 exercises (round 2)
# Chapter 7's two rivals of DyLam, written by the student and compared with
# dylam_np/weighting/lagrangian.py: Dynamic Weight Average's weights from the last two windows of
# episodes (Liu et al., CVPR 2019, Eq. 7) and one step of the Lagrange multipliers (RCPO's
# Eq. 10), each as a function of what the class reads.


def _ref_dwa_weights(returns, r_min, r_max, temperature, delta):
    """``DynamicWeightAverage.update()`` after the ``2 E`` episodes ``returns`` (oldest first)."""
    dwa = _DWA(r_min, r_max, queue_len=len(returns) // 2, temperature=temperature, delta=delta)
    for row in returns:
        dwa.add_episode(row)
    return dwa.update()


def _ref_lagrangian_update(mu, mean_return, r_min, r_max, lr):
    """One ``LagrangianWeights.update()`` from the multipliers ``mu``, on a queue of one
    episode whose return is ``mean_return``: the new ``(mu, weights)``."""
    lagrangian = _Lagrangian(r_min, r_max, queue_len=1, lr=lr)
    lagrangian.mu = np.array(mu, dtype=np.float64)
    lagrangian.add_episode(mean_return)
    weights = lagrangian.update()
    return lagrangian.mu.copy(), weights


REFERENCES.update({
    "check_dwa_weights": _ref_dwa_weights,
    "check_lagrangian_update": _ref_lagrangian_update,
})


def _ch7_ranges(rng, n):
    r_min = rng.uniform(-3.0, 0.0, n)
    return r_min, r_min + rng.uniform(0.5, 4.0, n)


def check_dwa_weights(fn, seed=0):
    """``fn(returns, r_min, r_max, temperature, delta) -> weights``: Dynamic Weight Average.

    ``returns[2E, N]``: the last ``2 E`` episodes' returns, oldest first. The earlier window
    is the first ``E`` rows, the recent one the last ``E``; each window's mean return gives a
    loss ``L_i = max(zeta_i, delta)`` (``zeta``: Eq. 4.6, clipped to [0, 1]), and
    ``w_i = L_i(recent) / L_i(earlier)``, ``weights = softmax(w / temperature)``, summing to 1
    (``weighting.DynamicWeightAverage.update``).
    """
    rng = np.random.default_rng(seed)
    cases = []

    def add(label, E, n, temperature, delta, level, r_min=None, r_max=None):
        if r_min is None:
            r_min, r_max = _ch7_ranges(rng, n)
        returns = r_min + (r_max - r_min) * level(np.arange(2 * E)[:, None] / (2 * E), n)
        cases.append((label, {"returns": returns, "r_min": r_min, "r_max": r_max,
                              "temperature": temperature, "delta": delta}))

    def drifting(t, n):  # each component learned at its own speed, noisily
        return np.minimum(1.0, rng.uniform(0.2, 1.5, n) * t + rng.uniform(0.0, 0.3, n)) \
            + 0.05 * rng.standard_normal((t.size, n))

    add("N=3, E=5, T=2, three components learned at three speeds", 5, 3, 2.0, 1e-3, drifting)
    add("N=1, E=1: one component", 1, 1, 2.0, 1e-3, drifting)
    add("N=4, E=3, returns below R_min and above R_max", 3, 4, 2.0, 1e-3,
        lambda t, n: rng.uniform(-0.5, 1.5, (t.size, n)))
    add("N=3, E=2, component 1 at R_max in both windows: its losses floored at delta", 2, 3,
        2.0, 1e-3, lambda t, n: np.where(np.arange(n) == 1, 1.0, rng.uniform(0.1, 0.9, (t.size, n))))
    add("N=2, E=4, T=0.05: a sharp softmax", 4, 2, 0.05, 1e-3, drifting)
    add("N=3, E=1, T=0.5, component 0 falls from R_max to R_min: a ratio of 1 / delta", 1, 3,
        0.5, 1e-3, lambda t, n: np.where(np.arange(n) == 0, 1.0 - 2 * t, rng.uniform(0.2, 0.8, n)))
    add("N=3, E=5, delta=0.1", 5, 3, 2.0, 0.1,
        lambda t, n: np.where(np.arange(n) == 2, 0.97, drifting(t, n)))
    lunar_min, lunar_max = -np.ones(10), np.ones(10)
    add("N=10, E=10, T=2, a lander that always crashes: Land (the last) stays at R_min", 10, 10,
        2.0, 1e-3, lambda t, n: np.where(np.arange(n) == n - 1, 0.0, drifting(t, n)),
        lunar_min, lunar_max)
    return run_cases("check_dwa_weights", fn, cases, REFERENCES["check_dwa_weights"],
                     ("weights",))


def check_lagrangian_update(fn, seed=0):
    """``fn(mu, mean_return, r_min, r_max, lr) -> (mu, weights)``: one step of the multipliers.

    ``mu (N,)``: the multipliers before the step; ``mean_return (N,)``: the mean return of
    the last ``E`` episodes. Each multiplier takes a step of projected gradient ascent on its
    component's shortfall, in units of its range: ``mu_i <- max(0, mu_i + lr (R_max_i - R_i) /
    (R_max_i - R_min_i))``; ``weights = mu / sum(mu)``, or ``1/N`` each if every ``mu_i`` is 0
    (``weighting.LagrangianWeights.update``). Returns new arrays; ``mu`` is not changed.
    The last case chains 40 steps, each from the ``mu`` your previous step returned.
    """
    check = "check_lagrangian_update"
    if not callable(fn):
        raise ExerciseError(f"{check} needs your function, got a {type(fn).__name__}")
    rng = np.random.default_rng(seed)
    cases = []

    def add(label, mu, level, lr):
        r_min, r_max = _ch7_ranges(rng, len(mu))
        cases.append((label, {"mu": np.asarray(mu, dtype=np.float64),
                              "mean_return": r_min + (r_max - r_min) * np.asarray(level),
                              "r_min": r_min, "r_max": r_max, "lr": lr}))

    add("N=3, mu = 1: the first step, every component short of R_max", np.ones(3),
        rng.uniform(0.0, 0.8, 3), 0.05)
    add("N=4, grown multipliers, components 1 and 3 past R_max", rng.uniform(0.5, 3.0, 4),
        [0.3, 1.4, 0.6, 1.2], 0.05)
    add("N=3, a step below 0 for component 2: projected to 0", [1.0, 0.5, 0.02],
        [0.2, 0.9, 1.5], 0.5)
    add("N=2, every mu 0 and every return past R_max: uniform weights", np.zeros(2),
        [1.3, 1.1], 0.05)
    add("N=1: one component", [2.0], [0.4], 0.05)
    add("N=10, lr=0.05, returns from below R_min to above R_max", rng.uniform(0.0, 2.0, 10),
        rng.uniform(-0.5, 1.5, 10), 0.05)
    add("N=3, lr=2: a large step", rng.uniform(0.0, 1.0, 3), rng.uniform(0.0, 1.0, 3), 2.0)
    for k, (label, args) in enumerate(cases, 1):
        where = f"{check} failed on case {k} of {len(cases) + 1} ({label})"
        expected = REFERENCES[check](*copy.deepcopy(list(args.values())))
        compare_outputs(where, ("mu", "weights"), expected, call_checked(where, fn, args))
    # the last case: 40 steps in a row, the shortfalls shrinking as the components are learned
    label = "N=3, lr=0.05, 40 steps in a row from mu = 1, each from the mu your last step returned"
    r_min, r_max = _ch7_ranges(rng, 3)
    mine, ref, speed = np.ones(3), np.ones(3), rng.uniform(0.5, 2.0, 3)
    for step in range(1, 41):
        where = f"{check} failed on case {len(cases) + 1} of {len(cases) + 1} ({label}), step {step}"
        level = np.minimum(1.2, (step / 30.0) ** speed) + 0.05 * rng.standard_normal(3)
        args = {"mu": mine, "mean_return": r_min + (r_max - r_min) * level, "r_min": r_min,
                "r_max": r_max, "lr": 0.05}
        expected = REFERENCES[check](ref, *copy.deepcopy(list(args.values()))[1:])
        got = call_checked(where, fn, args)
        compare_outputs(where, ("mu", "weights"), expected, got)
        ref, mine = expected[0], np.array(got[0], dtype=np.float64)
    return f"{check}: passed on {len(cases) + 1} random cases"
