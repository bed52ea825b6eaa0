"""``python -m dylam_np.compare``: each cell of an arm's row against a direct computation."""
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


@pytest.fixture
def arms(tmp_path):
    """Two arms of four seeds, 150 episodes each: ``good`` climbs past 200, ``bad`` not."""
    data = {}
    for arm, (low, high) in (("good", (100.0, 300.0)), ("bad", (0.0, 150.0))):
        for seed in (1, 2, 3, 4):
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
        final = [data[arm, s][0][-100:].mean() for s in (1, 2, 3, 4)]
        landed = [data[arm, s][1][-100:].mean() for s in (1, 2, 3, 4)]
        auc = [data[arm, s][0].mean() for s in (1, 2, 3, 4)]
        cells = rows[arm].split()
        assert cells[1] == "4"
        assert float(cells[2]) == pytest.approx(np.sort(final)[1:3].mean(), abs=0.05)  # n=4: cut 1
        assert float(cells[5]) == pytest.approx(np.sort(landed)[1:3].mean(), abs=0.005)
        assert float(cells[8]) == pytest.approx(np.sort(auc)[1:3].mean(), abs=0.05)
    good = [data["good", s][0][-100:].mean() for s in (1, 2, 3, 4)]
    bad = [data["bad", s][0][-100:].mean() for s in (1, 2, 3, 4)]
    pairs = np.mean([1.0 if g > b else 0.5 if g == b else 0.0 for g in good for b in bad])
    assert rows["bad"].split()[-3] == f"{pairs:.2f}"
    firsts = []
    for s in (1, 2, 3, 4):
        mean100 = np.convolve(data["good", s][0], np.ones(100) / 100, mode="valid")
        hit = np.flatnonzero(mean100 >= 200)
        firsts.append(10 * (hit[0] + 100) if hit.size else np.inf)
    assert f"{sum(np.isfinite(firsts))}/4, {np.median(firsts) / 1000:.0f}k" in rows["good"]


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
        cells = rows[arm].split()
        # n = 3: rliable's IQM cuts int(0.25 n) = 0 runs at each end, the plain mean
        assert float(cells[2]) == pytest.approx(np.mean(goal), abs=0.005)
        assert float(cells[5]) == pytest.approx(np.mean(move), abs=0.0005)
        assert float(cells[8]) == pytest.approx(np.mean(auc), abs=0.005)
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
    assert rows["slow"].split()[-3] == f"{pairs:.2f}"


def test_soccer_and_lunar_runs_are_not_compared_together(arms, soccer, capsys):
    assert compare.main([str(arms[0]), str(soccer[0])]) == 2
    assert "mix Lunar Lander and soccer runs" in capsys.readouterr().err
