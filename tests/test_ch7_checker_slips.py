"""Chapter 7's statistics checkers name the classic slips (course/exercises/ch7.py): each slip is
planted in the written-out solution, and the message must name it; the right answer passes, and
a wrong answer that is none of the slips is given none of their names."""
from statistics import NormalDist

import numpy as np
import pytest

from dylam_np.course import solutions as sol
from dylam_np.course.exercises import ExerciseError, check_iqm_bootstrap_ci, \
    check_probability_of_improvement

iqm = sol.ch7.interquartile_mean


def bootstrap(statistic=iqm, point_statistic=None, pooled=False, levels=None, normal_ddof=None,
              reseeded=False):
    """The solution's interval with one slip made."""
    point_statistic = point_statistic or statistic

    def ci(scores, reps, confidence, seed):
        tasks = [np.asarray(v, dtype=float) for v in scores.values()]
        if pooled:
            tasks = [np.concatenate(tasks)]
        rng = np.random.default_rng(seed)
        rows = []
        if reseeded:
            for _ in range(reps):
                rng = np.random.default_rng(seed)
                rows.append(np.concatenate([t[rng.integers(0, len(t), len(t))] for t in tasks]))
        else:
            drawn = [t[rng.integers(0, len(t), size=(reps, len(t)))] for t in tasks]
            rows = [np.concatenate([d[r] for d in drawn]) for r in range(reps)]
        replicates = [statistic(row) for row in rows]
        point = point_statistic(np.concatenate(tasks))
        if normal_ddof is not None:
            half = NormalDist().inv_cdf(0.5 + confidence / 2) * np.std(replicates, ddof=normal_ddof)
            return point, point - half, point + half
        a = (1 - confidence) / 2
        return (point, *np.quantile(replicates, [a, 1 - a] if levels is None else levels(confidence)))
    return ci


def message(check, fn):
    with np.errstate(all="ignore"), pytest.raises(ExerciseError) as err:
        check(fn)
    return str(err.value)


BOOTSTRAP_SLIPS = [
    ("mean instead of the IQM", bootstrap(statistic=np.mean), "the mean where the IQM goes"),
    ("mean replicates, IQM point", bootstrap(statistic=np.mean, point_statistic=iqm),
     "the mean where the IQM goes"),
    ("pooled", bootstrap(pooled=True), "resample all tasks' runs pooled"),
    ("90% where 95% is asked, a level slip", bootstrap(levels=lambda c: [0.05, 0.95]),
     "your interval is the 90% one"),  # at 95%, also the tails' share not halved
    ("95% always, a level slip", bootstrap(levels=lambda c: [0.025, 0.975]),
     "your interval is the 95% one, the case asks for 90%: a percentile level off"),
    ("alpha not halved, a level slip", bootstrap(levels=lambda c: [1 - c, c]),
     "cut at 1 - confidence and confidence"),
    ("normal interval, ddof 0", bootstrap(normal_ddof=0), "with ddof=0"),
    ("normal interval, ddof 1", bootstrap(normal_ddof=1), "with ddof=1"),
    ("fixed resample", bootstrap(reseeded=True), "every replicate is the same resample"),
]


@pytest.mark.parametrize("label, fn, named", BOOTSTRAP_SLIPS, ids=[s[0] for s in BOOTSTRAP_SLIPS])
def test_each_bootstrap_slip_is_named(label, fn, named):
    text = message(check_iqm_bootstrap_ci, fn)
    assert named in text, text
    assert "percentile level off" in text or "level" not in label, text
    families = {"the mean where the IQM goes", "resample all tasks' runs pooled", "ddof=",
                "every replicate is the same resample"}
    assert sum(f in text for f in families) <= 1, text


def test_the_right_interval_passes_and_an_unknown_slip_gets_no_name():
    assert check_iqm_bootstrap_ci(bootstrap()).endswith("passed on 7 random cases")
    assert check_iqm_bootstrap_ci(sol.ch7.iqm_bootstrap_ci).endswith("passed on 7 random cases")
    shifted = lambda *args: tuple(v + 1.0 for v in bootstrap()(*args))  # noqa: E731
    text = message(check_iqm_bootstrap_ci, shifted)
    assert not any(n in text for _, _, n in BOOTSTRAP_SLIPS), text


PAIRED = "the runs treated as paired: you compare run i of X with run i of Y only"

IMPROVEMENT_SLIPS = [
    ("paired", lambda x, y: np.mean(x > y) + 0.5 * np.mean(x == y), PAIRED, "case 1 of 7"),
    ("paired, ties ignored", lambda x, y: np.mean(x > y), PAIRED, "case 1 of 7"),
    ("ties lose", lambda x, y: (x[:, None] > y[None, :]).mean(), "a tie counted as a loss for X",
     "case 2 of 7"),
    ("ties win", lambda x, y: (x[:, None] >= y[None, :]).mean(), "a tie counted as a win for X",
     "case 2 of 7"),
]


@pytest.mark.parametrize("label, fn, named, where", IMPROVEMENT_SLIPS,
                         ids=[s[0] for s in IMPROVEMENT_SLIPS])
def test_each_improvement_slip_is_named(label, fn, named, where):
    text = message(check_probability_of_improvement, fn)
    assert named in text and where in text, text


def test_the_right_probability_passes_and_a_wrong_one_gets_no_name():
    assert check_probability_of_improvement(sol.ch7.probability_of_improvement).endswith(
        "passed on 7 random cases")
    text = message(check_probability_of_improvement, lambda x, y: 1.0 - (x[:, None] > y[None, :]).mean())
    assert "paired" not in text and "a tie counted" not in text, text
