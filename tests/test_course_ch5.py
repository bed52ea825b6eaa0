"""Tests of dylam_np/course/ch5.py: what Chapter 5's helpers compute (the curves a figure
draws, the rows a table prints, the numbers read off the shipped summaries), not pixels."""
import warnings

import numpy as np
import pytest
from matplotlib.figure import Figure

from dylam_np.experiments import sweeps as experiments

from dylam_np.experiments import arms
from dylam_np.course import ch5
from dylam_np.figures.notebook import drawn
from dylam_np.runs.run_dir import load_csv
from dylam_np.experiments.measures import summary_window_std

DATA = ch5.DATA
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # Box2D's SWIG types


def arm(group, name, seeds=(1, 2, 3)):
    return [str(DATA / group / f"{name}__{s}") for s in seeds]


@pytest.fixture(scope="module")
def gym():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import gymnasium
        import envs  # noqa: F401
    return gymnasium


def test_components_table_lists_each_component_and_its_range(gym):
    text = ch5.components_table(gym.make("dylam/VSSStrat-v0"))
    lines = text.splitlines()
    assert lines[0].startswith("| # | component | DyLam range") and len(lines) == 2 + 4
    assert lines[2:] == ["| 1 | Move | [0, 0.5] |", "| 2 | Ball | [0, 1] |",
                         "| 3 | Energy | [-2, -1] |", "| 4 | Goal | [0, 1] |"]


def test_a_random_episode_telescopes(gym):
    from envs.lunar_lander_strat import LunarLanderStrat
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        env = gym.make("dylam/LunarLanderStrat-v0")
    episode = ch5.play_random_episode(env, 0)
    obs, actions, rewards = episode["obs"], episode["actions"], episode["rewards"]
    assert obs.shape == (len(actions) + 1, 8) and rewards.shape == (len(actions), 10)
    last = actions[-1]
    phi_T = LunarLanderStrat.potential(obs[-1], float(last in (1, 3)), float(last == 2))
    phi_0 = LunarLanderStrat.potential(obs[0], 0.0, 0.0)
    assert np.allclose(rewards[:, :9].sum(axis=0), np.subtract(phi_T, phi_0), atol=1e-9)
    assert episode["terminated"] and not episode["landed"] and rewards[-1, 9] == -1
    assert round(episode["original"], 1) == -190.0      # the notebook's episode
    again = ch5.play_random_episode(env, 0)
    assert np.array_equal(again["rewards"], rewards)     # seeded


def test_the_scripted_attacker_scores_and_its_frames_are_drawn(gym):
    env = gym.make("dylam/VSSStrat-v0", render_mode="rgb_array")
    attack = ch5.attacker_episode(env, 0, frame_at=40)
    env.close()
    assert attack["goal"] == 1 and attack["length"] == 51 and len(attack["frames"]) == 2
    assert set(attack["returns"]) == {"Move", "Ball", "Energy", "Goal"}
    fig = ch5.plot_frames(attack["frames"], ["reset", "after 40 steps"])
    assert isinstance(fig, Figure) and [len(ax.images) for ax in fig.axes] == [1, 1]
    assert [ax.get_title() for ax in fig.axes] == ["reset", "after 40 steps"]
    assert np.array_equal(fig.axes[0].images[0].get_array(), attack["frames"][0])


def test_tables_2_and_3_rows_hold_the_thesis_and_the_code(capsys):
    rows2, rows3 = ch5.table2_rows(), ch5.table3_rows()
    assert len(rows2) == len(ch5.TABLE_2) + 2 and len(rows3) == 15
    assert all(t2 == thesis for _, thesis, t2, _ in rows2)       # table2_preset() is Table 2
    assert all(ours == thesis for _, thesis, ours in rows3)      # PPOConfig() is Table 3
    soccer = dict((label, ours) for label, _, _, ours in rows2)
    assert soccer["Actor units (hidden)"] == "128x128" and soccer["DyLam soft update (tau)"] == 0.0
    ch5.print_table("Table 3", ["thesis", "ours"], rows3[:2], (10, 27))
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{'Table 3':40} {'thesis':>10} {'ours':>27}"
    assert out[2] == f"{'Actor / critic alpha':40} {'0.00025':>10} {'0.00025':>27}"


def test_the_run_figures_draw_the_csv_files():
    lunar, soccer = arm("ppo_lunar", "dylam")[0], arm("soccer", "DyLam")[0]
    names, steps, lam = ch5.read_weights(lunar)
    assert len(names) == 10 and lam.shape == (len(steps), 10)
    fig = ch5.plot_lunar_run(lunar)
    x, y = drawn(fig, 0)["Land"]
    assert np.array_equal(x, steps) and np.array_equal(y, lam[:, names.index("Land")])
    metrics = load_csv(f"{lunar}/metrics.csv")
    assert np.array_equal(drawn(fig, 1)["episode"][1], metrics["original_return"])
    fig = ch5.plot_soccer_run(soccer)
    losses = load_csv(f"{soccer}/losses.csv")
    assert np.array_equal(drawn(fig, 2)[r"OU $\sigma$"][1], losses["sigma"])
    assert np.array_equal(drawn(fig, 1)["critic loss (Eq. 4.10)"][1], losses["critic_loss"],
                          equal_nan=True)
    assert set(drawn(fig, 0)) == {"Move", "Ball", "Energy", "Goal"}


def test_mean_se_and_below():
    m, se = ch5.mean_se([1.0, 2.0, 3.0])
    assert m == 2.0 and np.isclose(se, 1 / np.sqrt(3))
    fig = Figure()
    ax = fig.subplots()
    ax.plot([0, 1, 2, 3], [0, 0, 5, np.nan], label="a")
    ax.plot([0, 1, 2, 3], [1, 1, 1, 1], label="b")
    assert ch5.below(fig, "a", "b") == (2 / 3, 3)


def test_window_std_and_the_smoothing_change_of_fig_18():
    """Fig. 18b's numbers from the shipped summaries, as ch5 prints them and ch6 quotes them:
    -70% with Table 2's tau, -67% with the rescaled one, within 50-iteration windows."""
    dirs = arm("soccer_grid", "DyLam", (1, 2))
    w = ch5.window_std(dirs, "actor_loss_rolling_std")
    assert np.allclose(w, [summary_window_std([d]) for d in dirs])
    assert ch5.smoothing_change(np.array([1.0, 1.0]), np.array([2.0, 2.0])) == -0.5
    change = ch5.fig18_change()
    assert list(change) == ["tau = 0", "tau = 0.99999 (Table 2)", "tau = 0.9999455 (rescaled)"]
    assert np.array_equal(change["tau = 0"][0], w) and change["tau = 0"][1] == 0
    assert [f"{100 * c:+.0f}%" for _, c in change.values()] == ["+0%", "-70%", "-67%"]


def test_numbers_read_off_the_shipped_summaries():
    W = load_csv(f"{arm('ppo_lunar', 'dylam')[0]}/weights.csv")
    early = ch5.phase_weights(W, ["Land"], 0.0, 0.5)
    assert np.isclose(early[0], W["lambda_Land"][:len(W["step"]) // 2].mean())
    dirs = arm("ppo_lunar", "dylam")
    at = ch5.mean_at(dirs, np.array([250_000, 500_000]))
    assert at.shape == (2,) and np.isclose(ch5.mean_at(dirs, 500_000), at[1])
    assert round(float(ch5.mean_at(dirs, 250_000)), 1) == -65.7       # Fig. 17's text
    report = arm("lunar_compare", "dylam", arms.REPORT_SEEDS)
    thesis = arm("lunar_compare", "dylam_thesis", arms.REPORT_SEEDS)
    firsts = ch5.facts_first_reach(report)
    assert sum(f is not None for f in firsts) == 9 and ch5.median_step(firsts) == 428_455.5
    assert ch5.median_step([1, None, None]) == np.inf
    assert np.sum(ch5.lowest_entropy(thesis) < 0.2) == 4 and ch5.lowest_entropy(report).min() > 0.5
    assert ch5.first_at_least(arm("soccer", "DyLam"), "goal", 0.5, 40_100) == [226_608, 237_431,
                                                                               302_606]


def test_the_tau_rescaling_rows_are_the_experiments_numbers(capsys):
    rows = ch5.tau_rescaling_rows()
    assert [(u, t) for _, u, t in rows] == [(395_000, 0.99999), (72_500, 0.99999),
                                            (72_500, arms.SMOOTH_TAU_SCALED)]
    ch5.print_tau_rescaling(rows)
    out = capsys.readouterr().out.splitlines()
    assert out[1].split()[-3:] == ["100,000", "25.3%", "1.9%"]
    assert out[3].split()[-3:] == ["18,349", "25.3%", "1.9%"]


def test_arm_weights_and_how_much_they_moved():
    lam = ch5.arm_weights(arm("soccer_tau", "DyLam_smooth", (1, 2)), arms.COMPONENTS)
    assert lam.shape[0] == 2 and lam.shape[2] == 4
    assert ch5.weights_moved(np.array([[[0, 1], [1, 0]]])) == 2.0
    assert round(ch5.weights_moved(lam), 4) == 0.0019                  # Fig. 18's table
