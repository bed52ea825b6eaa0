"""``python -m dylam_np.compare``: each cell of an arm's row against a direct computation."""
import re

import numpy as np
import pytest

from dylam_np.experiments import compare, stats
from dylam_np.runs.run_writer import RunWriter


def _write_run(path, returns, landed):
    run = RunWriter(str(path), {"out": str(path)}, ["a", "b"], ["loss"], success_key="landed")
    for k, (r, s) in enumerate(zip(returns, landed)):
        run.log_episode({"step": 10 * (k + 1), "original_return": r, "returns": [0.0, 0.0],
                         "length": 5, "success": float(s)})
    run.close()


SEEDS = (1, 2, 3, 4, 5)

#: A cell's centre: an IQM with its interval, or with fewer runs their mean or median.
_CENTRE = re.compile(r"(-?\d+\.\d+) (?:\[[^\]]*\]|\((?:mean|median) of \d\))")


def _centres(row):
    """The three measures of a row (final, landed or Move return, whole run), in order."""
    return [float(x) for x in _CENTRE.findall(row)]


@pytest.fixture
def arms(tmp_path):
    """Two arms of five seeds, 150 episodes each: ``good`` climbs past 200, ``bad`` not."""
    data = {}
    for arm, (low, high) in (("good", (100.0, 300.0)), ("bad", (0.0, 150.0))):
        for seed in SEEDS:
            rng = np.random.default_rng(seed + (10 if arm == "bad" else 0))
            ret = np.linspace(low, high, 150) + rng.normal(scale=30.0, size=150)
            land = rng.random(150) < (0.8 if arm == "good" else 0.3)
            _write_run(tmp_path / f"{arm}__{seed}", ret, land)
            data[arm, seed] = (ret, land)
    return tmp_path, data


def test_each_cell_is_the_iqm_of_the_runs_and_the_improvement_is_over_all_pairs(arms):
    top, data = arms
    lines = compare.table_lines(compare.collect([str(top)], 200.0), reference="good", reps=300)
    rows = {line.split()[0]: line for line in lines[2:]}
    for arm in ("good", "bad"):
        final = [data[arm, s][0][-100:].mean() for s in SEEDS]
        landed = [data[arm, s][1][-100:].mean() for s in SEEDS]
        auc = [data[arm, s][0].mean() for s in SEEDS]
        assert rows[arm].split()[1] == "5"
        got = _centres(rows[arm])
        # n = 5: rliable's IQM cuts int(0.25 n) = 1 run at each end
        assert got[0] == pytest.approx(np.sort(final)[1:4].mean(), abs=0.05)
        assert got[1] == pytest.approx(np.sort(landed)[1:4].mean(), abs=0.005)
        assert got[2] == pytest.approx(np.sort(auc)[1:4].mean(), abs=0.05)
    good = [data["good", s][0][-100:].mean() for s in SEEDS]
    bad = [data["bad", s][0][-100:].mean() for s in SEEDS]
    pairs = np.mean([1.0 if g > b else 0.5 if g == b else 0.0 for g in good for b in bad])
    if min(good) > max(bad):   # every good run above every bad one: no interval to give
        assert rows["bad"].endswith(f"{pairs:.2f}, full separation")
    else:
        assert re.search(rf"{pairs:.2f} \[\d\.\d\d, \d\.\d\d\]$", rows["bad"])
    firsts = []
    for s in SEEDS:
        mean100 = np.convolve(data["good", s][0], np.ones(100) / 100, mode="valid")
        hit = np.flatnonzero(mean100 >= 200)
        firsts.append(10 * (hit[0] + 100) if hit.size else np.inf)
    assert f"{sum(np.isfinite(firsts))}/5, {np.median(firsts) / 1000:.0f}k" in rows["good"]


def test_fewer_than_five_runs_give_their_mean_or_median_and_no_interval(arms):
    top, data = arms
    for seeds, what in (([1, 2, 3], "mean of 3"), ([1, 2, 3, 4], "median of 4")):
        lines = compare.table_lines(compare.collect([str(top)], 200.0, seeds=seeds), "good",
                                    reps=100)
        row = next(line for line in lines[2:] if line.startswith("bad"))
        final = [data["bad", s][0][-100:].mean() for s in seeds]
        centre = np.mean(final) if len(seeds) == 3 else np.median(final)
        assert f"{centre:.1f} ({what})" in row and "[" not in row


def test_under_the_table_each_seed_and_the_exact_tests(arms):
    scipy_stats = pytest.importorskip("scipy.stats")
    top, data = arms
    got = compare.collect([str(top)], 200.0)
    lines = compare.seed_lines(got, reference="good")
    good = np.array([data["good", s][0][-100:].mean() for s in SEEDS])
    bad = np.array([data["bad", s][0][-100:].mean() for s in SEEDS])
    row = next(line for line in lines if line.strip().startswith("bad") and ": " in line
               and "Mann" not in line)
    assert row.split()[1:] == [x for s, v in zip(SEEDS, bad) for x in (f"{s}:", f"{v:.1f}")]
    test = next(line for line in lines if "Mann-Whitney" in line)
    u = scipy_stats.mannwhitneyu(good, bad, alternative="two-sided", method="exact")
    assert f"Mann-Whitney U {u.statistic:g} of 25, p = {u.pvalue:.3g}" in test
    assert f"mean difference {good.mean() - bad.mean():.1f}" in test
    # the first step at 200, a run that never reaches it ranked after all that do: U and the
    # exact p by enumerating every split of the ten runs into two arms of five
    firsts = {arm: [] for arm in ("good", "bad")}
    for arm in firsts:
        for s in SEEDS:
            mean100 = np.convolve(data[arm, s][0], np.ones(100) / 100, mode="valid")
            hit = np.flatnonzero(mean100 >= 200)
            firsts[arm].append(10 * (hit[0] + 100) if hit.size else 10 ** 9)
    g, b = np.array(firsts["good"], float), np.array(firsts["bad"], float)
    u_of = lambda x, y: sum(1.0 if a > c else 0.5 if a == c else 0.0 for a in x for c in y)
    u = u_of(g, b)
    pooled = np.concatenate([g, b])
    import itertools
    splits = [u_of(pooled[list(i)], np.delete(pooled, list(i)))
              for i in itertools.combinations(range(10), 5)]
    p = np.mean([abs(x - 12.5) >= abs(u - 12.5) - 1e-9 for x in splits])
    assert f"first step later in {u:g} of 25 pairs, p = {p:.3g}" in test


def test_the_same_files_print_the_same_table(arms):
    top, _ = arms
    a = compare.table_lines(compare.collect([str(top)], 200.0), "good", reps=200, seed=3)
    b = compare.table_lines(compare.collect([str(top)], 200.0), "good", reps=200, seed=3)
    assert a == b


@pytest.mark.parametrize("argv, message", [
    (["nowhere"], "'nowhere' is not a directory"),
    (["{top}", "--reference", "nope"], "--reference 'nope' is not an arm here (arms: bad, good)"),
    (["{top}", "--target", "nan"], "--target must be a finite number, got nan"),
])
def test_bad_input_is_one_line(arms, argv, message, capsys):
    top, _ = arms
    assert compare.main([a.format(top=top) for a in argv]) == 2
    assert capsys.readouterr().err == f"python -m dylam_np.compare: error: {message}\n"


def test_seeds_keeps_only_the_seeds_asked_for(arms):
    top, _ = arms
    got = compare.collect([str(top)], 200.0, seeds=[2, 4])
    assert {a: sorted(r) for a, r in got.items()} == {"bad": [2, 4], "good": [2, 4]}
    assert compare.main([str(top), "--seeds", "2-3", "--reps", "50"]) == 0


def _write_soccer_run(path, goals, move):
    names = ["Move", "Ball", "Energy", "Goal"]
    run = RunWriter(str(path), {"out": str(path)}, names, ["loss"], success_key="goal")
    for k, (g, m) in enumerate(zip(goals, move)):
        run.log_episode({"step": 100 * (k + 1), "original_return": float("nan"),
                         "returns": [m, 0.0, -1.5, g], "length": 50, "success": float(g)})
    run.close()


@pytest.fixture
def soccer(tmp_path):
    """Two soccer arms of three seeds, 160 episodes each: ``fast`` scores more goals."""
    data, top = {}, tmp_path / "soccer"
    for arm, p in (("fast", (0.2, 0.9)), ("slow", (0.0, 0.4))):
        for seed in (1, 2, 3):
            rng = np.random.default_rng(seed + (10 if arm == "slow" else 0))
            goals = (rng.random(160) < np.linspace(*p, 160)).astype(float)
            goals[rng.random(160) < 0.05] = -1.0
            move = rng.normal(0.3, 0.1, size=160)
            _write_soccer_run(top / f"{arm}__{seed}", goals, move)
            data[arm, seed] = (goals, move)
    return top, data


def test_a_soccer_row_is_the_goal_score_the_move_return_and_their_improvement(soccer):
    top, data = soccer
    arms = compare.collect([str(top)])
    lines = compare.table_lines(arms, reference="fast", reps=300)
    assert "goal score" in lines[1] and "Move return" in lines[1] and "reached 0.5" in lines[1]
    rows = {line.split()[0]: line for line in lines[2:]}
    for arm in ("fast", "slow"):
        goal = [data[arm, s][0][-100:].mean() for s in (1, 2, 3)]
        move = [data[arm, s][1][-100:].mean() for s in (1, 2, 3)]
        auc = [data[arm, s][0].mean() for s in (1, 2, 3)]
        got = _centres(rows[arm])
        # n = 3: rliable's IQM would cut int(0.25 n) = 0 runs at each end; the cell says mean
        assert "(mean of 3)" in rows[arm]
        assert got[0] == pytest.approx(np.mean(goal), abs=0.005)
        assert got[1] == pytest.approx(np.mean(move), abs=0.0005)
        assert got[2] == pytest.approx(np.mean(auc), abs=0.005)
        firsts = []
        for s in (1, 2, 3):
            mean100 = np.convolve(data[arm, s][0], np.ones(100) / 100, mode="valid")
            hit = np.flatnonzero(mean100 >= 0.5)
            firsts.append(100 * (hit[0] + 100) if hit.size else np.inf)
        reached = sum(np.isfinite(firsts))
        assert f"{reached}/3, " in rows[arm]
        if reached >= 2:
            assert f"{reached}/3, {np.median(firsts) / 1000:.0f}k" in rows[arm]
    fast = [data["fast", s][0][-100:].mean() for s in (1, 2, 3)]
    slow = [data["slow", s][0][-100:].mean() for s in (1, 2, 3)]
    pairs = np.mean([1.0 if f > s else 0.5 if f == s else 0.0 for f in fast for s in slow])
    # three runs a side: the probability alone (a bootstrap of three runs is their range)
    assert re.search(rf"  {pairs:.2f}(, full separation)?$", rows["slow"])


def test_soccer_and_lunar_runs_are_not_compared_together(arms, soccer, capsys):
    assert compare.main([str(arms[0]), str(soccer[0])]) == 2
    assert "mix Lunar Lander and soccer runs" in capsys.readouterr().err


def test_reps_that_would_not_fit_in_memory_are_one_line(arms, capsys):
    """``--reps 1000000000`` once tried to allocate tens of GiB; it is refused before."""
    top, _ = arms
    assert compare.main([str(top), "--reps", "1000000000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "reps 1000000000 needs about" in err and "GiB" in err


def _write_env_run(path, env, returns):
    run = RunWriter(str(path), {"out": str(path), "env": env}, ["a", "b"], ["loss"])
    for k, r in enumerate(returns):
        run.log_episode({"step": 10 * (k + 1), "original_return": r, "returns": [0.0, 0.0],
                         "length": 5, "success": np.nan})
    run.close()


def test_an_arm_whose_runs_are_of_different_environments_is_refused(tmp_path, capsys):
    _write_env_run(tmp_path / "dylam__1", "tests.toy_envs:ToyVec-v0", np.zeros(120))
    _write_env_run(tmp_path / "dylam__2", "tests.toy_envs:ToyOne-v0", np.zeros(120))
    assert compare.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert ("arm 'dylam' mixes environments: seed 1 is of 'tests.toy_envs:ToyVec-v0', seed 2 "
            "of 'tests.toy_envs:ToyOne-v0'") in err, err


def test_the_reached_column_is_lunar_landers_or_an_explicit_targets(tmp_path, capsys):
    for arm in ("dylam", "scalar"):
        for seed in (1, 2):
            _write_env_run(tmp_path / f"{arm}__{seed}", "tests.toy_envs:ToyVec-v0",
                           np.linspace(0, 1, 120))
    assert compare.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "reached" not in out and "first step" not in out, out
    assert compare.main([str(tmp_path), "--target", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "reached 0.5" in out and "first step later" in out, out
