"""Tests of dylam_np/course/ch6.py: what Chapter 6's demonstrations compute and what its
figures draw (the curves' data, not pixels)."""
import numpy as np
import pytest

from dylam_np.course import ch6
from dylam_np.figures.notebook import drawn
from dylam_np.theory import fig3_mdp

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # Box2D's SWIG types


@pytest.fixture(scope="module")
def skills():
    return ch6.three_skills()


def test_first_reaching():
    values = np.array([[0.1, 0.0], [0.95, 0.2], [0.5, 0.3]])
    assert ch6.first_reaching(values).tolist() == [1, -1]
    assert ch6.first_reaching(values, 0.25).tolist() == [1, 2]


def test_chapter_1s_sweep_is_rerun():
    assert ch6.chapter1_iterations() == {0.9: 57, 0.5: 101, 0.2: 251}


def test_dylam_run_is_chapter_4s_loop(skills):
    run = ch6.dylam_run(skills)
    assert ch6.first_reaching(run.expected_returns).tolist() == [26, 71, 135]
    assert run.lam.shape == (ch6.LOOP["n_iterations"], 3)


def test_the_smoothing_study_and_its_figure(skills):
    study = ch6.smoothing_study(skills)
    assert [s["mastered"] for s in study.values()] == [141, 136, 135, 175]
    assert study[0.9]["window_std"] < 0.2 * study[0.0]["window_std"]
    assert study[0.9]["run_std"] > 0.75 * study[0.0]["run_std"]
    table = ch6.smoothing_table(study)
    assert table.rows[0][2].endswith("(+0%)") and table.rows[2][2].endswith("(-92%)")
    fig = ch6.plot_smoothing_weights(study, (0.0, 0.9))
    for k, tau in enumerate((0.0, 0.9)):
        curves = drawn(fig, k)
        assert list(curves) == list(ch6.SKILL_NAMES)
        assert np.array_equal(curves["hard"][1], study[tau]["run"].lam[:, 2])


def test_the_three_ranges_and_their_figure(skills):
    runs = ch6.range_runs(skills)
    assert list(runs) == list(ch6.EASY_RANGES)
    low = runs["easy's R_max too low [0, 0.5]"]
    assert np.all(low.lam[100:, 0] == 0) and 0.5 < low.expected_returns[-1, 0] < 0.8
    fig = ch6.plot_range_runs(runs)
    assert len(fig.axes) == 6
    assert np.array_equal(drawn(fig, 3)["easy"][1], runs["as designed [0, 1]"].lam[:, 0])
    assert np.array_equal(drawn(fig, 1)["easy"][1], low.expected_returns[:, 0])
    rows = ch6.range_table(runs).rows
    assert rows[0][1] == "[ 26  71 135]" and rows[1][1] == "[ -1  64 128]"


def test_random_lunar_episodes_and_ys_telescoping():
    episodes = ch6.random_lunar_episodes(5, 0)
    G, y = episodes["G"], episodes["names"].index("Y")
    assert G.shape == (5, 10) and np.allclose(G[:, y], np.abs(episodes["y_0"])
                                              - np.abs(episodes["y_T"]), atol=1e-6)
    assert np.array_equal(ch6.random_lunar_episodes(5, 0)["G"], G)       # seeded
    assert episodes["ranges"].shape == (10, 2)


def test_the_competing_components_and_their_figure():
    fig3 = fig3_mdp()
    runs = ch6.competing_runs(fig3)
    final = {l1: run.expected_returns[-1, 0] for l1, run in runs["static"].items()}
    assert all(abs(v - 0.5) > 0.1 for v in final.values())
    assert all(abs(run.expected_returns[-100:, 0].mean() - 0.5) < 0.05 for run in runs["dylam"])
    assert runs["specialist"].expected_returns[-1, 1] > 0.95
    fig = ch6.plot_competing(runs)
    curves = drawn(fig)
    assert np.array_equal(curves["DyLam (3 seeds)"][1], runs["dylam"][0].expected_returns[:, 0])
    x, _ = curves[r"then $\lambda$ = (0, 1): an $R_2$ specialist"]
    assert x[0] == ch6.MO["n_iterations"]
    assert np.array_equal(ch6.static_path(fig3, 0.45), ch6.static_path(fig3, 0.45, seed=1))
    l_half = ch6.weight_ending_at_half(fig3)
    assert round(l_half, 4) == 0.4910 and abs(ch6.static_path(fig3, l_half)[-1] - 0.5) < 1e-3


def test_two_budgets_part_at_the_second_update():
    one, two = ch6.first_updates(1_000_000), ch6.first_updates(2_000_000)
    assert one[0][0] == two[0][0] == 2.5e-4 and np.array_equal(one[0][1], two[0][1])
    assert one[1][0] < two[1][0] and not np.array_equal(one[1][1], two[1][1])


def test_the_results_table():
    table = ch6.results_table()
    assert table.header == ["result (docs/results.md)", "value"]
    assert [row[0] for row in table.rows] == [q[0] for q in ch6.RESULTS_QUOTES]
