"""Tests of dylam_np/experiments/stats.py: rliable's IQM, stratified bootstrap CIs and probability of
improvement (Agarwal et al., NeurIPS 2021).

Every expected value comes from an independent computation: a hand-sorted slice, a double
loop over pairs of runs, or the exact bootstrap distribution enumerated over all ``n^n``
resamples of a tiny sample; the module's own functions never produce an expected value.
"""
import itertools
import math

import numpy as np
import pytest

from dylam_np.experiments import stats
from dylam_np.experiments.stats import (iqm, mean, probability_of_improvement,
                            probability_of_improvement_ci, stratified_bootstrap_ci)

# ---- IQM and mean -------------------------------------------------------------------------

# 10 values, unequal gaps: cutting 2 from each end (int(0.25 * 10)) leaves 1, 2, 4, 8, 16, 32
TEN = [64.0, -50.0, 8.0, 1000.0, 0.0, 2.0, 32.0, 1.0, 16.0, 4.0]


def test_iqm_of_ten_cuts_two_from_each_end():
    assert iqm(TEN) == (1 + 2 + 4 + 8 + 16 + 32) / 6  # 10.5; cutting 3 or 1 gives 7.5, 15.875


def test_iqm_pools_all_runs_of_all_tasks():
    assert iqm(np.reshape(TEN, (5, 2))) == 10.5  # runs x tasks, flattened
    assert iqm({"a": TEN[:3], "b": TEN[3:]}) == 10.5  # not the mean of per-task IQMs


@pytest.mark.parametrize("n", range(1, 14))
def test_iqm_is_a_hand_sorted_slice(n):
    cuts = {1: 0, 2: 0, 3: 0, 4: 1, 5: 1, 6: 1, 7: 1, 8: 2, 9: 2, 10: 2, 11: 2, 12: 3, 13: 3}
    values = np.random.default_rng(n).exponential(size=n) ** 3  # skewed: the cut matters
    kept = sorted(values.tolist())[cuts[n]:n - cuts[n]]
    assert iqm(values) == pytest.approx(sum(kept) / len(kept), rel=1e-12)


def test_mean_is_the_mean_of_task_means():
    assert mean({"a": [1.0, 2.0, 3.0], "b": [10.0]}) == 6.0  # not the pooled mean, 4
    assert mean([[1.0, 10.0], [3.0, 20.0]]) == 8.5


# ---- probability of improvement -----------------------------------------------------------


def poi_by_pairs(xs, ys):
    """P(X > Y) + 0.5 P(X = Y) of one task by a double loop over its pairs of runs."""
    total = 0.0
    for a in xs:
        for b in ys:
            total += 1.0 if a > b else 0.5 if a == b else 0.0
    return total / (len(xs) * len(ys))


def test_poi_worked_example_with_ties():
    # pairs: (1,1) tie, (1,2) loss, four wins of 3: (0.5 + 4) / 6; without ties 4/6, ties as
    # wins 5/6
    assert probability_of_improvement({"t": [1.0, 3.0, 3.0]}, {"t": [1.0, 2.0]}) == 0.75


def test_poi_matches_the_double_loop_averaged_over_tasks():
    rng = np.random.default_rng(5)
    x = {"a": rng.integers(0, 4, 7), "b": rng.integers(0, 3, 4), "c": rng.normal(size=3)}
    y = {"a": rng.integers(0, 4, 5), "b": rng.integers(0, 3, 9), "c": rng.normal(size=6)}
    expected = sum(poi_by_pairs(x[t], y[t]) for t in x) / 3
    assert probability_of_improvement(x, y) == pytest.approx(expected, abs=1e-15)
    assert probability_of_improvement(y, x) == pytest.approx(1.0 - expected, abs=1e-15)
    arr_x, arr_y = rng.integers(0, 3, (6, 2)), rng.integers(0, 3, (4, 2))  # runs x tasks
    expected = (poi_by_pairs(arr_x[:, 0], arr_y[:, 0]) + poi_by_pairs(arr_x[:, 1], arr_y[:, 1])) / 2
    assert probability_of_improvement(arr_x, arr_y) == pytest.approx(expected, abs=1e-15)


# ---- the bootstrap against its exact distribution -----------------------------------------


def exact_distribution(columns, statistic):
    """``statistic`` over every stratified resample (each task's runs drawn with
    replacement, tasks independently): all of them equally likely."""
    per_task = [list(itertools.product(c, repeat=len(c))) for c in columns]
    return np.array([statistic([np.array(r) for r in combo])
                     for combo in itertools.product(*per_task)])


def assert_is_quantile(exact, q, alpha, tol):
    """``q`` is an ``alpha``-quantile of ``exact`` to within ``tol`` in probability:
    P(V < q) <= alpha <= P(V <= q)."""
    assert np.mean(exact < q - 1e-12) <= alpha + tol, (q, alpha)
    assert np.mean(exact <= q + 1e-12) >= alpha - tol, (q, alpha)


def recorder(statistic):
    """``statistic``, keeping a copy of every sample it is called on in ``.seen`` and what
    it returned in ``.values``."""
    def call(sample):
        call.seen.append(np.array(sample, dtype=float))
        call.values.append(statistic(sample))
        return call.values[-1]
    call.seen, call.values = [], []
    return call


# With 10,000 replicates the DKW inequality puts the empirical CDF within 0.02 of the exact
# one everywhere with probability > 1 - 2 exp(-2 * 10,000 * 0.02^2) = 1 - 7e-4.
REPS, TOL = 10_000, 0.02


def test_replicates_follow_the_exact_bootstrap_distribution():
    sample = [0.0, 1.0, 3.0, 7.0]  # 4^4 = 256 resamples
    exact = exact_distribution([sample], lambda cols: cols[0].mean())
    stat = recorder(lambda s: float(np.mean(s)))
    stratified_bootstrap_ci(np.array(sample)[:, None], stat, reps=REPS)
    assert all(set(s.ravel()) <= set(sample) and s.shape == (4, 1) for s in stat.seen)
    replicates = np.array([s.mean() for s in stat.seen[:REPS]])
    for v in np.unique(exact):
        assert abs(np.mean(replicates <= v) - np.mean(exact <= v)) < TOL, v


@pytest.mark.parametrize("confidence", [0.5, 0.8, 0.95])
def test_interval_is_the_percentile_interval_of_the_exact_distribution(confidence):
    sample = [[0.0, 0.0], [1.0, 10.0], [3.0, 30.0]]  # correlated tasks: 3^3 * 3^3 resamples
    exact = exact_distribution([[0.0, 1.0, 3.0], [0.0, 10.0, 30.0]],
                               lambda cols: np.mean([c.mean() for c in cols]))
    point, low, high = stratified_bootstrap_ci(sample, mean, reps=REPS, confidence=confidence)
    assert point == (4 / 3 + 40 / 3) / 2
    alpha = (1 - confidence) / 2
    assert_is_quantile(exact, low, alpha, TOL)
    assert_is_quantile(exact, high, 1 - alpha, TOL)


@pytest.mark.parametrize("confidence", [0.5, 0.95])
def test_poi_interval_resamples_x_and_y_independently(confidence):
    x, y = [0.0, 1.0, 2.0], [0.5, 1.0, 3.0]  # same run count: a paired resampling would fit
    exact = exact_distribution([x, y], lambda cols: poi_by_pairs(cols[0], cols[1]))
    point, low, high = probability_of_improvement_ci({"t": x}, {"t": y}, reps=REPS,
                                                     confidence=confidence)
    assert point == poi_by_pairs(x, y) == 3.5 / 9
    alpha = (1 - confidence) / 2
    assert_is_quantile(exact, low, alpha, TOL)
    assert_is_quantile(exact, high, 1 - alpha, TOL)


def test_bootstrap_mean_of_the_mean_is_the_sample_mean():
    sample = np.random.default_rng(3).normal(size=(10, 1))
    stat = recorder(mean)
    point, low, high = stratified_bootstrap_ci(sample, stat, reps=REPS)
    replicate_means = np.array([s.mean() for s in stat.seen[:REPS]])
    # E*[mean*] = sample mean; the MC error of the average of REPS replicates is
    # sd / sqrt(n * REPS) with sd the plug-in sd: allow 4 of them
    mc_error = sample.std() / math.sqrt(10 * REPS)
    assert abs(replicate_means.mean() - sample.mean()) < 4 * mc_error
    assert point == stat.values[-1] == pytest.approx(sample.mean(), rel=1e-15)
    # the interval: the replicates' 2.5% and 97.5% points, linearly interpolated between
    # order statistics (np.percentile's default, which rliable's arch backend uses)
    ranked = np.sort(stat.values[:REPS])
    for bound, p in ((low, 0.025), (high, 0.975)):
        h = p * (REPS - 1)
        k = int(h)
        assert bound == pytest.approx(ranked[k] + (h - k) * (ranked[k + 1] - ranked[k]),
                                      rel=1e-13)


def test_a_constant_task_never_varies_in_replicates():
    scores = {"flat": [5.0, 5.0, 5.0], "varied": [0.0, 1.0, 2.0, 3.0]}
    seen = []
    stratified_bootstrap_ci(scores, lambda s: seen.append(s) or float(np.mean(s["varied"])),
                            reps=500)
    assert len(seen) == 501  # 500 replicates, then the point estimate on the scores
    assert all(list(s) == ["flat", "varied"] for s in seen)
    assert all(s["flat"].tolist() == [5.0, 5.0, 5.0] for s in seen)  # no run from "varied"
    assert all(set(s["varied"].tolist()) <= {0.0, 1.0, 2.0, 3.0} for s in seen)
    assert len({tuple(s["varied"]) for s in seen}) > 50  # and "varied" is resampled


# ---- determinism --------------------------------------------------------------------------


def test_a_seed_fixes_the_interval_and_leaves_the_global_rng_alone():
    scores = np.random.default_rng(1).normal(size=(10, 2))
    np.random.seed(0)
    first = stratified_bootstrap_ci(scores, iqm, reps=300, seed=7)
    poi_first = probability_of_improvement_ci(scores, scores[::-1] + 0.1, reps=300, seed=7)
    assert np.random.random() == np.random.RandomState(0).random_sample()
    assert stratified_bootstrap_ci(scores, iqm, reps=300, seed=7) == first
    assert probability_of_improvement_ci(scores, scores[::-1] + 0.1, reps=300,
                                         seed=7) == poi_first
    assert stratified_bootstrap_ci(scores, iqm, reps=300, seed=8) != first
    assert probability_of_improvement_ci(scores, scores[::-1] + 0.1, reps=300,
                                         seed=8) != poi_first


# ---- errors -------------------------------------------------------------------------------

GOOD = np.zeros((3, 1))


@pytest.mark.parametrize("call, message", [
    (lambda: iqm([]), r"^scores is empty: no scores$"),
    (lambda: iqm([[1.0, 2.0], [np.nan, 0.0]]), r"^scores: score 2 is nan, scores must be finite$"),
    (lambda: mean({"a": [1.0, np.inf]}), r"^scores: task 'a': run 1 is inf, "),
    (lambda: stratified_bootstrap_ci({}, iqm), r"^scores is an empty dict: no tasks$"),
    (lambda: stratified_bootstrap_ci({"a": [1.0], "b": []}, iqm),
     r"^scores: task 'b' is empty: no runs$"),
    (lambda: stratified_bootstrap_ci([1.0, 2.0, 3.0], iqm), r"2-D array .* got shape \(3,\)$"),
    (lambda: stratified_bootstrap_ci(np.zeros((0, 2)), iqm), r"got shape \(0, 2\)$"),
    (lambda: stratified_bootstrap_ci(GOOD, iqm, reps=0), r"^reps must be an integer >= 1, got 0$"),
    (lambda: stratified_bootstrap_ci(GOOD, iqm, reps=2.5), r"^reps must be .*, got 2.5$"),
    (lambda: stratified_bootstrap_ci(GOOD, iqm, confidence=1.0),
     r"^confidence must be in \(0, 1\), got 1.0$"),
    (lambda: stratified_bootstrap_ci(GOOD, iqm, confidence=0), r"^confidence .*, got 0$"),
    (lambda: stratified_bootstrap_ci(GOOD, iqm, confidence=95), r"^confidence .*, got 95$"),
    (lambda: stratified_bootstrap_ci(GOOD, lambda s: s[:, 0]),
     r"^statistic must return one number, got shape \(3,\)$"),
    (lambda: probability_of_improvement({"a": [1.0]}, {"b": [1.0]}),
     r"^x and y must have the same tasks, got x: \['a'\] and y: \['b'\]$"),
    (lambda: probability_of_improvement(GOOD, np.zeros((3, 2))),
     r"^x and y must have the same tasks, got x: \[0\] and y: \[0, 1\]$"),
    (lambda: probability_of_improvement_ci(GOOD, [[1.0], [np.nan]]),
     r"^y: task 0: run 1 is nan, scores must be finite$"),
    (lambda: probability_of_improvement_ci(GOOD, GOOD, confidence=-0.5),
     r"^confidence .*, got -0.5$"),
])
def test_bad_input_is_a_one_line_value_error(call, message):
    with pytest.raises(ValueError, match=message) as err:
        call()
    assert "\n" not in str(err.value)


def test_iqm_curve_is_the_iqm_at_every_point_and_its_interval_the_bootstrap_s():
    rng = np.random.default_rng(5)
    curves = rng.normal(size=(6, 4)).cumsum(axis=1)
    point, low, high = stats.iqm_curve_ci(curves, reps=400, seed=2)
    for j in range(4):
        assert point[j] == pytest.approx(stats.iqm(curves[:, j]), abs=1e-12)
        # the same replicates, one point at a time, through the scalar bootstrap's definition
        idx = np.random.default_rng(2).integers(0, 6, size=(400, 6))
        reps = [stats.iqm(curves[i, j]) for i in idx]
        assert (low[j], high[j]) == pytest.approx(tuple(np.quantile(reps, [0.025, 0.975])),
                                                  abs=1e-12)
    assert np.all(low <= point) and np.all(point <= high)


def test_iqm_curve_refuses_nan():
    with pytest.raises(ValueError, match="curves: score 1 is nan"):
        stats.iqm_curve_ci([[0.0, np.nan]])


# --------------------------------------------------------------------------- exact tests

def test_the_exact_tests_by_hand():
    """x = [3, 4] against y = [1, 2]: of the C(4, 2) = 6 equal splits, U takes 0, 1, 2, 2, 3, 4
    and the mean difference -2, -1, 0, 0, 1, 2; both p-values are 2/6."""
    u, p = stats.mann_whitney_exact([3.0, 4.0], [1.0, 2.0])
    assert (u, p) == (4.0, pytest.approx(1 / 3, abs=1e-15))
    d, p = stats.permutation_test([3.0, 4.0], [1.0, 2.0])
    assert (d, p) == (2.0, pytest.approx(1 / 3, abs=1e-15))
    assert stats.mann_whitney_exact([1.0, 1.0], [1.0, 1.0]) == (2.0, 1.0)  # all tied
    assert stats.separation([3.0, 4.0], [1.0, 2.0]) == "x above"
    assert stats.separation([1.0], [2.0, 3.0]) == "y above"
    assert stats.separation([1.0, 3.0], [2.0]) is None


@pytest.mark.parametrize("n, m, shift", [(3, 3, 2.0), (5, 5, 0.5), (10, 10, 0.8), (4, 7, 1.0),
                                          (10, 3, -0.3)])
def test_the_exact_tests_agree_with_scipy(n, m, shift):
    st = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng([n, m])
    x, y = rng.normal(shift, 1.0, n), rng.normal(0.0, 1.0, m)
    u, p = stats.mann_whitney_exact(x, y)
    ref = st.mannwhitneyu(x, y, method="exact", alternative="two-sided")
    assert u == ref.statistic and p == pytest.approx(ref.pvalue, rel=1e-12)
    d, p = stats.permutation_test(x, y)
    # two-sided as P(|d| >= |d_observed|) (scipy's "two-sided" doubles the smaller one-sided p)
    ref = st.permutation_test((x, y), lambda a, b: abs(a.mean() - b.mean()), vectorized=False,
                              permutation_type="independent", n_resamples=10 ** 7,
                              alternative="greater")
    assert d == pytest.approx(x.mean() - y.mean(), rel=1e-15)
    assert p == pytest.approx(ref.pvalue, rel=1e-12)


def test_mann_whitney_with_ties_is_the_exact_permutation_distribution_of_u():
    """With tied runs scipy's exact Mann-Whitney assumes no ties; the permutation distribution
    of U itself (scipy.stats.permutation_test, every split) is what this one must be."""
    st = pytest.importorskip("scipy.stats")
    x, y = np.array([0.1, 0.5, 0.5, 0.9, 0.9]), np.array([0.0, 0.1, 0.5, 0.5])

    def u(a, b):
        return np.sum(a[:, None] > b[None, :]) + 0.5 * np.sum(a[:, None] == b[None, :])
    ref = st.permutation_test((x, y), lambda a, b: abs(u(a, b) - a.size * b.size / 2),
                              vectorized=False, permutation_type="independent",
                              n_resamples=10 ** 6, alternative="greater")
    got_u, got_p = stats.mann_whitney_exact(x, y)
    assert got_u == u(x, y) and got_p == pytest.approx(ref.pvalue, rel=1e-12)


def test_the_exact_tests_refuse_what_they_cannot_do():
    with pytest.raises(ValueError, match="x is empty"):
        stats.mann_whitney_exact([], [1.0])
    with pytest.raises(ValueError, match="y: run 1 is nan"):
        stats.permutation_test([1.0], [2.0, float("nan")])
    with pytest.raises(ValueError, match="splits of 20 \\+ 20 runs"):
        stats.permutation_test(np.arange(20.0), np.arange(20.0))


def test_a_statistic_that_returns_nan_is_refused_not_turned_into_a_nan_interval():
    scores = np.array([[1.0], [2.0], [3.0], [4.0]])
    # finite on the runs themselves, NaN on a resample that repeats a run
    distinct_mean = lambda s: s.mean() if np.unique(s).size == s.size else np.nan  # noqa: E731
    with pytest.raises(ValueError, match=r"^statistic returned nan on replicate \d+; it must "):
        stats.stratified_bootstrap_ci(scores, distinct_mean, reps=10)
    with pytest.raises(ValueError, match=r"statistic returned nan on the scores themselves"):
        stats.stratified_bootstrap_ci(scores, lambda s: np.nan, reps=10)


def test_a_bootstrap_too_large_for_memory_is_refused_with_what_would_fit():
    # the bytes counted: 16 per draw, and for the improvement 24 per pair of runs per replicate
    assert stats.bootstrap_bytes(100, 10) == 16 * 100 * 10
    assert stats.bootstrap_bytes(100, 10, 5) == 16 * 100 * 15 + 24 * 100 * 50
    stats.check_bootstrap_memory(100, 10, 5, limit=stats.bootstrap_bytes(100, 10, 5))
    with pytest.raises(ValueError, match=r"^reps 1000 needs about .* GiB for the bootstrap of "
                                         r"10 x 5 runs, .* at most about 100 replicates fit$"):
        stats.check_bootstrap_memory(1000, 10, 5, limit=stats.bootstrap_bytes(100, 10, 5))
