"""Tests of dylam_np/course/ch1.py: Chapter 1's runs, the numbers it reads off them, its figures.

The figures are checked by what they draw (``figures.notebook.drawn``), not by their pixels:
each curve must be the run's own data.
"""
import csv
from pathlib import Path

import numpy as np
import pytest

from dylam_np.course import ch1
from dylam_np.figures.notebook import drawn
from dylam_np.runs.run_plots import check_drawn
from dylam_np.theory import weighted_policy_ascent
from dylam_np.weighting import DyLam, StaticWeights, dynamic_weights

GRID = Path(__file__).resolve().parents[1] / "docs" / "data" / "soccer_grid"


@pytest.fixture(scope="module")
def hand():
    return ch1.hand_sweep()


@pytest.fixture(scope="module")
def dylam_runs():
    return ch1.dylam_seeds()


def test_first_both_mastered_is_the_first_row_with_every_skill_at_the_level():
    successes = np.array([[0.1, 0.0], [0.95, 0.2], [0.85, 0.91], [0.9, 0.92], [0.99, 0.99]])
    assert ch1.first_both_mastered(successes) == 3          # row 2: the easy skill slipped back
    assert ch1.first_mastered(successes) == [1, 2]
    assert ch1.first_both_mastered(successes, level=0.5) == 2
    assert ch1.first_both_mastered(successes[:3]) is None
    assert ch1.first_mastered(successes[:2]) == [1, None]


def test_the_sweep_is_the_chapter_s_loop_run_once_per_weight(hand, dylam_runs):
    assert list(hand) == list(ch1.HAND_GRID) and len(hand) == 19
    assert ch1.HAND_GRID[0] == 0.05 and ch1.HAND_GRID[-1] == 0.95
    mdp = ch1.two_skills()
    direct = weighted_policy_ascent(mdp, StaticWeights([0.7, 0.3]), seed=0, **ch1.RUN)
    assert np.array_equal(direct.theta, hand[0.3].theta)
    direct = weighted_policy_ascent(mdp, DyLam([0, 0], [1, 1], queue_len=10, tau=0.9), seed=2,
                                    **ch1.RUN)
    assert np.array_equal(direct.theta, dylam_runs[2].theta)
    assert ch1.hand_sweep() is hand                            # cached: one computation


def test_the_table_rows_give_each_weighting_its_score(hand, dylam_runs):
    rows = ch1.score_rows(hand, dylam_runs)
    assert len(rows) == 22
    assert rows[0] == ["(0.95, 0.05)", "> 300"]
    assert rows[9] == ["(0.50, 0.50)", 101]
    assert [r[1] for r in rows[-3:]] == [58, 58, 59]


def test_the_replayed_zeta_gives_back_dylam_s_own_weights(dylam_runs):
    for run in dylam_runs:
        zeta = ch1.replayed_zeta(run, [0, 0], [1, 1], tau=ch1.TAU)
        assert zeta.shape == run.lam.shape and np.all((zeta >= 0) & (zeta <= 1))
        assert np.allclose([dynamic_weights(z) for z in zeta], run.lam, rtol=0, atol=1e-15)


def test_weight_flips_reads_the_moves_off_the_weights(dylam_runs):
    run = dylam_runs[0]
    zeta = ch1.replayed_zeta(run, [0, 0], [1, 1])
    flips = ch1.weight_flips(run, zeta)
    lam = run.lam
    assert (flips["easy_done"], flips["hard_done"]) == (13, 58)
    assert lam[flips["low"], 0] == lam[13:58, 0].min()
    for k in flips["cross"]:
        assert (lam[k - 1, 0] > lam[k - 1, 1]) != (lam[k, 0] > lam[k, 1])
    assert flips["cross"][0] == 135
    assert np.diff(lam[:, 0]).max() == lam[flips["largest"], 0] - lam[flips["largest"] - 1, 0]
    assert flips["fails"] == int(10 - run.sampled_returns[flips["largest"], :, 0].sum())
    for k, failed, rose in flips["jumps"]:
        assert k > 58 and abs(lam[k, 0] - lam[k - 1, 0]) > 0.1
        assert failed == [i for i in (0, 1) if (run.sampled_returns[k, :, i] == 0).any()]
        assert lam[k, rose] > lam[k - 1, rose]


def test_fig_1_draws_each_skill_s_success(hand, dylam_runs):
    fig = check_drawn(ch1.plot_skills_learned(hand, dylam_runs[0]))
    for k in (0, 1):
        curves = drawn(fig, k)
        assert np.array_equal(curves["DyLam (ranges only)"][1],
                              dylam_runs[0].expected_returns[:, k])
        assert np.array_equal(curves["by hand (0.5, 0.5)"][1], hand[0.5].expected_returns[:, k])
        assert len(curves) == 5  # four runs and the 0.9 line


def test_fig_2_draws_the_score_of_every_hand_choice(hand, dylam_runs):
    fig = check_drawn(ch1.plot_price_of_hand_choice(hand, dylam_runs))
    curves = drawn(fig)
    lams, scores = curves["by hand, one run per weight"]
    assert np.allclose(lams, [0.2 + 0.05 * k for k in range(16)])
    assert scores[0] == 251 and scores[list(np.round(lams, 2)).index(0.9)] == 57
    assert np.allclose(curves["by hand, not within 300"][0], [0.05, 0.1, 0.15])
    band = fig.axes[0].patches[0]
    assert (band.get_y(), band.get_y() + band.get_height()) == (57, 60)  # DyLam's 58-59, +- 1


def test_fig_3_draws_the_first_80_iterations_of_the_weights(dylam_runs):
    run = dylam_runs[0]
    curves = drawn(check_drawn(ch1.plot_dylam_weights(run, last=80)))
    assert np.array_equal(curves[r"$\lambda_{hard}$"][1], run.lam[:81, 1])
    assert np.array_equal(curves["easy skill's success"][1], run.expected_returns[:81, 0])
    mastered = sorted(xs[0] for label, (xs, _) in curves.items() if label.startswith("_"))
    assert mastered == [13, 58]  # the dotted lines where each skill is mastered


def test_fig_4_marks_every_iteration_in_which_a_skill_failed(dylam_runs):
    run = dylam_runs[0]
    zeta = ch1.replayed_zeta(run, [0, 0], [1, 1])
    fig = check_drawn(ch1.plot_weight_flips(run, zeta, start=58))
    top, bottom = drawn(fig, 0), drawn(fig, 1)
    failed = (run.sampled_returns < 1).any(axis=1)
    for k, skill in enumerate(("easy", "hard")):
        ticks = top[f"{skill} skill failed in an episode"][0]
        assert np.array_equal(ticks, 58 + np.flatnonzero(failed[58:, k]))
    assert np.array_equal(top[r"$\lambda_{easy}$"][1], run.lam[58:, 0])
    assert np.array_equal(bottom[r"$\zeta_{hard}$"][1], zeta[58:, 1])
    assert fig.axes[1].get_yscale() == "log"


def test_the_soccer_grid_scores_are_the_summaries_last_rows():
    goal, n_runs, steps = ch1.soccer_grid_goal_scores()
    assert n_runs == 28 and len(goal) == 14 and steps == 300157
    last = []
    for seed in (1, 2):
        with open(GRID / f"DyLam__{seed}" / "metrics.csv") as f:
            last.append(list(csv.DictReader(f))[-1])
    assert goal["DyLam"] == pytest.approx(np.mean([float(row["goal"]) for row in last]))


def test_show_dataflow_draws_every_box_of_the_method():
    from dylam_np.figures.diagram import box_texts
    fig = ch1.show_dataflow()
    texts = [t.get_text() for ax in fig.axes for t in ax.texts] + [t.get_text() for t in fig.texts]
    for title, _ in box_texts().values():
        assert any(title in t for t in texts), title
