"""Tests of dylam_np/course/ch7.py: what Chapter 7's helpers compute from the shipped summaries.

The drivers of section 1's exercises must drive a student's functions exactly as the training
loop drives the rivals' classes; the tables must read what ``compare`` and the run summaries
hold (the "reached 200" column, run by run; the weights; the margin over DyLam as printed).
"""
import numpy as np
import pytest

from dylam_np.experiments import compare
from dylam_np.course import solutions as sol, ch7
from dylam_np.experiments.sweeps import SWEEPS
from dylam_np.experiments.arms import REPORT_SEEDS
from dylam_np.weighting import DyLam, DynamicWeightAverage, LagrangianWeights

DATA = "docs/data/lunar_compare"


@pytest.fixture(scope="module")
def arms():
    return compare.collect([DATA], 200.0)


def dirs(arm):
    return ch7.run_dirs(DATA, arm, REPORT_SEEDS)


def test_the_toy_stream_is_section_1s():
    returns = ch7.toy_returns()
    assert returns.shape == (60, 3)
    rng = np.random.default_rng(0)
    progress = np.linspace(0, 1, 60)
    expected = np.stack([np.minimum(1.0, 2 * progress), 0.6 * progress, np.full(60, 0.1)], axis=1)
    assert np.array_equal(returns, expected + rng.normal(scale=0.03, size=(60, 3)))


@pytest.mark.parametrize("episodes", [3, 9, 10, 60])
def test_the_solutions_driven_like_the_classes_give_the_classes_weights(episodes):
    returns = ch7.toy_returns()[:episodes]
    dwa = DynamicWeightAverage([0.0] * 3, [1.0] * 3, queue_len=5)
    lagrangian = LagrangianWeights([0.0] * 3, [1.0] * 3, queue_len=5, lr=0.05)
    for r in returns:
        for m in (dwa, lagrangian):
            m.add_episode(r)
        w_dwa, w_lagrangian = dwa.update(), lagrangian.update()
    mine = ch7.toy_weights(sol.ch7.dwa_weights, sol.ch7.lagrangian_update, returns, np.zeros(3),
                           np.ones(3), queue_len=5)
    np.testing.assert_allclose(mine["DWA"], w_dwa, rtol=1e-12, atol=0)
    np.testing.assert_allclose(mine["Lagrangian"], w_lagrangian, rtol=1e-12, atol=0)


def test_the_first_reach_column_run_by_run_agrees_with_the_table(arms, capsys):
    firsts = ch7.print_first_reach(arms, ("dylam", "dylam_thesis", "static_tuned"))
    out = capsys.readouterr().out
    assert "dylam_thesis  6/10 reach 200: " in out and "702k* 780k* never" in out
    table = {line.split()[0]: line for line in compare.table_lines(arms, reference="dylam")[2:]}
    for arm, steps in firsts.items():
        assert steps == sorted(steps, key=lambda x: (x is None, x or 0))   # nevers last
        median = np.median([np.inf if x is None else x for x in steps])
        shown = "never" if not np.isfinite(median) else f"{median / 1e3:.0f}k"
        assert f"{sum(x is not None for x in steps)}/{len(steps)}, {shown}" in table[arm]
    assert firsts["static_tuned"].count(None) == 7


def test_the_weight_table_reads_the_summaries(capsys):
    facts = ch7.print_weight_table(dirs, ("dylam", "dwa", "lagrangian"))
    assert "Land 200k" in capsys.readouterr().out
    for arm, f in facts.items():
        w = ch7.weights_of(dirs(arm))
        land = np.mean([x["lambda_Land"][len(x["lambda_Land"]) // 2:].mean() for x in w])
        assert f["second_half"]["Land"] == pytest.approx(land, rel=1e-12)
        assert sum(f["second_half"].values()) == pytest.approx(1.0, abs=0.02)   # weights sum 1
    assert facts["dwa"]["second_half"]["Land"] < 0.1 < facts["dylam"]["second_half"]["Land"]
    assert facts["lagrangian"]["moves"] < facts["dylam"]["moves"] < facts["dwa"]["moves"]
    assert facts["lagrangian"]["at_step"] < facts["dylam"]["at_step"]


def test_the_dylam_floor_shows_in_the_second_half():
    half = ch7.second_half_weights(dirs("dylam"))
    assert min(half.values()) == pytest.approx(0.02, abs=1e-9)   # the lunar preset's floor


def test_the_margin_over_dylam_as_printed_depends_on_the_seeds(arms, capsys):
    five = compare.collect([DATA, "docs/data/lunar_ranges"], 200.0,
                           seeds=SWEEPS["lunar-ranges"].seeds)
    margins = ch7.print_margins({"ten": arms, "five": five}, "dylam_thesis")
    out = capsys.readouterr().out
    assert "ten: IQM final return dylam 222.0, dylam_thesis 193.5; " in out
    assert "P(dylam > dylam_thesis) = 0.77 [0.53, 0.96]" in out
    assert "P(dylam > dylam_thesis) = 0.52 [0.16, 0.88]" in out
    assert margins["five"]["iqm"][1] > margins["five"]["iqm"][0]
    assert margins["five"]["seeds"] == list(SWEEPS["lunar-ranges"].seeds)
    line = next(l for l in compare.table_lines(arms, reference="dylam") if l.startswith("dylam_thesis"))
    assert line.endswith("0.77 [0.53, 0.96]")   # the same seeded bootstrap as the table


def test_the_last_episodes_and_the_zero_weight_counts(capsys):
    last = ch7.last_episodes(["uniform", "dylam"], dirs)
    assert last["uniform"]["return_Land"] == pytest.approx(-1.0) and last["dylam"]["return_Land"] > 0.5
    assert "IQM over the seeds" in capsys.readouterr().out
    zeros = ch7.zero_weight_updates(ch7.run_dirs("docs/data/vss_compare", "dylam",
                                                 SWEEPS["vss-compare"].seeds), "Move")
    assert zeros == [768, 608, 560, 648, 711]
    totals = ch7.weight_update_totals(ch7.run_dirs("docs/data/vss_compare", "dylam",
                                                   SWEEPS["vss-compare"].seeds))
    assert totals == [1456, 1455, 1455, 1456, 1456]


def test_show_solutions_displays_each_folded_and_checks_it(monkeypatch, capsys):
    shown = []
    import IPython.display
    monkeypatch.setattr(IPython.display, "display", shown.append)
    from dylam_np.course.exercises import check_dwa_weights
    ch7.show_solutions([check_dwa_weights], {"dwa_weights": "my_dwa_weights"})
    assert len(shown) == 1 and shown[0].data.startswith("<details><summary>Solution: ")
    assert "def my_dwa_weights(" in shown[0].data
    assert capsys.readouterr().out.startswith("check_dwa_weights: passed on 8 random cases")


def test_dylam_drops_a_mastered_component_at_once():
    """Section 1's reading: DyLam's weight of the component mastered by episode 30 is 0 at 60."""
    dylam = DyLam([0.0] * 3, [1.0] * 3, queue_len=5, tau=0.0)
    for r in ch7.toy_returns():
        dylam.add_episode(r)
        w = dylam.update()
    assert w[0] < 1e-3 and w[2] == w.max()


def test_last_rows_are_the_iqm_of_each_runs_final_components(capsys):
    """Section 12's table: each cell is the IQM over seeds of a run's last 100-episode mean,
    which the summary's facts.json also holds (computed from the run's every episode)."""
    import json
    import os
    from dylam_np.experiments import stats
    top = "docs/data/mo_lunar_compare"
    seeds = SWEEPS["mo-lunar-compare"].seeds
    last = ch7.last_rows(["uniform_thesis"], lambda arm: ch7.run_dirs(top, arm, seeds))
    facts = [json.load(open(os.path.join(d, "facts.json")))
             for d in ch7.run_dirs(top, "uniform_thesis", seeds)]
    for k in range(4):
        expected = stats.iqm([f["final_components"][f"r{k}"] for f in facts])
        assert last["uniform_thesis"][f"return_r{k}"] == pytest.approx(expected, abs=1e-3)
    assert "main fuel" in capsys.readouterr().out
