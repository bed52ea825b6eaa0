"""Tests of dylam_np/course/ch4.py: Chapter 4's figures draw the data they are given (read
back from the drawn lines and images, not from pixels), its tables name code that exists,
and its agent set-ups build what the notebook says they build."""
import numpy as np
import pytest

from dylam_np import theory as T
from dylam_np.course import algorithm_tables, ch4 as course
from dylam_np.figures.notebook import drawn
from dylam_np.runs.run_plots import check_drawn
from dylam_np.weighting import DyLam, StaticWeights, dynamic_weights, smooth_returns


def test_first_reaching_gives_the_first_row_at_the_level_or_minus_one():
    values = np.array([[0.1, 0.0], [0.95, 0.2], [0.5, 0.3]])
    assert course.first_reaching(values).tolist() == [1, -1]
    assert course.first_reaching(values, level=0.25).tolist() == [1, 2]


def test_smoothing_figure_draws_eq_4_5_iterated():
    R_t = np.where(np.arange(12) < 3, 0.2, 0.8)
    r_bar = course.smoothed(R_t, 0.5)
    expected = [R_t[0]]
    for x in R_t[1:]:
        expected.append(smooth_returns(expected[-1], x, 0.5))
    np.testing.assert_allclose(r_bar, expected)
    curves = drawn(check_drawn(course.plot_smoothing(R_t, (0.0, 0.5))))
    np.testing.assert_allclose(curves[r"$\tau$ = 0.5: half-way after 1.0 updates"][1], r_bar)
    np.testing.assert_allclose(curves[r"$\tau$ = 0: no smoothing"][1], R_t)


def test_inverse_score_figure_and_the_weight_plane():
    r_bar = np.linspace(-1, 2, 7)
    curves = drawn(check_drawn(course.plot_inverse_score(r_bar, {"[0, 1]": (0.0, 1.0)})))
    np.testing.assert_allclose(curves[r"$[R_{min}, R_{max}]$ = [0, 1]"][1], np.clip(1 - r_bar, 0, 1))
    Z1, Z2, lam3 = course.weights_on_a_plane(n=5, zeta_3=0.5)
    assert lam3.shape == (5, 5, 3)
    np.testing.assert_allclose(lam3[1, 3], dynamic_weights(np.array([Z1[1, 3], Z2[1, 3], 0.5])))
    fig = check_drawn(course.plot_weights_of_zeta(Z1, Z2, lam3))
    for i, ax in enumerate(fig.axes[1:4]):
        np.testing.assert_allclose(ax.collections[0].get_array().reshape(5, 5), lam3[..., i])


def test_the_made_up_stream_and_its_figure():
    G = course.made_up_stream(0)
    assert G.shape == (60, 3) and np.all(np.abs(G[30:, 0] - 1.15) < 0.4) and np.all(G[:, 2] < 0.4)
    np.testing.assert_array_equal(G, course.made_up_stream(0))
    nan = np.full((60, 3), np.nan)
    nan[10:] = 0.5
    lams = np.full((60, 3), 1 / 3)
    fig = check_drawn(course.plot_stream(G, nan, nan, nan, lams, ["a", "b", "c"], 5))
    np.testing.assert_allclose(drawn(fig, 2)["b"][1], lams[:, 1])


def test_the_loop_figure_draws_each_runs_returns_and_weights():
    mdp = T.skills_mdp((1, 2), n_actions=3, gamma=0.99)
    loop = dict(n_iterations=20, step_size=3.0, n_episodes=4, seed=0)
    runs = {"DyLam": T.weighted_policy_ascent(mdp, DyLam([0, 0], [1, 1], queue_len=4, tau=0.5), **loop),
            "static": T.weighted_policy_ascent(mdp, StaticWeights([0.5, 0.5]), **loop)}
    fig = check_drawn(course.plot_loop(runs, ["easy", "hard"]))
    np.testing.assert_allclose(drawn(fig, 0)["hard"][1], runs["DyLam"].expected_returns[:, 1])
    np.testing.assert_allclose(drawn(fig, 3)["easy"][1], runs["static"].lam[:, 0])
    assert fig.axes[3].get_title().endswith("(fixed: 0.5, 0.5)")


def test_the_simulated_spread_of_r_bar_is_the_predicted_one():
    measured = course.simulated_r_bar_std(10, 0.0, np.random.default_rng(0), n_streams=4,
                                          n_updates=1500, burn_in=100)
    assert abs(measured / T.smoothed_return_noise(10, 0.0) - 1) < 0.12


def test_lambda_traces_feed_every_setting_the_same_episodes():
    fig3 = T.fig3_mdp()
    theta = np.zeros((4, 2))
    theta[:, 0] = 1.0
    pi = T.softmax_policy(theta)
    traces = course.lambda_traces(fig3, pi, [(1, 0.0), (3, 0.0)], seed=0, n_episodes=40, skip=10)
    assert set(traces) == {(1, 0.0), (3, 0.0)} and all(len(t) == 30 for t in traces.values())
    stream = T.sample_episode_returns(fig3, pi, np.random.default_rng([0, 49]), 40)
    d = DyLam([0, 0], [1, 1], queue_len=1, tau=0.0)
    first = []
    for g in stream:
        d.add_episode(g)
        first.append(d.update()[0])
    np.testing.assert_allclose(traces[1, 0.0], first[10:])


def test_the_gap_figure_draws_the_study_and_the_prediction():
    theta = np.zeros((4, 2))
    theta[:, 0] = 1.0
    study = T.dylam_gap_study(theta=theta, queue_lens=(1, 3), taus=(0.0, 0.5), n_updates=50,
                              n_seeds=2, burn_in=10, seed=0)
    predicted = 1.1 * study.mean_gap
    traces = {(1, 0.0): np.linspace(0, 1, 5)}
    fig = check_drawn(course.plot_gap_study(study, predicted, traces, 0.4))
    curves = [line.get_ydata() for line in fig.axes[1].get_lines()]
    np.testing.assert_allclose(curves[0], study.mean_gap[:, 0])
    np.testing.assert_allclose(curves[1], predicted[:, 0])


def test_the_algorithm_tables_name_code_that_exists():
    for rows in (algorithm_tables.ALGORITHM_3, algorithm_tables.ALGORITHM_4):
        table = algorithm_tables.code_table(rows)
        assert len(table.rows) == len(rows) and all(r[1].startswith("`") for r in table.rows)
    with pytest.raises(AssertionError):
        algorithm_tables.code_table([("a line", DyLam.update, "a snippet that is not there")])


def test_y_in_lunar_runs_reads_the_shipped_summaries(capsys):
    low, back = course.y_in_lunar_runs(arms=("tau0",), seeds=(1,))
    assert set(low) == {("tau0", 1)} and back["tau0", 1] > 0
    assert "tau0__1" in capsys.readouterr().out


def test_the_clip_figure_is_flat_beyond_the_clip():
    fig = check_drawn(course.plot_clip_per_sample(0.2))
    rho, L = drawn(fig)[r"$\hat R$ = +1"]
    np.testing.assert_allclose(L, np.minimum(rho, 1.2))


def test_the_toy_minibatch_composes_with_lam():
    from dylam_np.core.nn import MLP
    actor = MLP([8, 16, 4], "tanh", rng=np.random.default_rng(0))
    lam = np.random.default_rng(1).dirichlet(np.ones(10))
    mb, mb1 = course.toy_minibatch(actor, lam, np.random.default_rng(2), B=6)
    assert mb["advantages"].shape == (6, 10) and mb1["advantages"].shape == (6, 1)
    np.testing.assert_allclose(mb1["returns"][:, 0], mb["returns"] @ lam)
    assert mb1["obs"] is mb["obs"] and np.all(mb["actions"] < 4)


def test_the_agent_set_ups():
    pytest.importorskip("Box2D")
    from dylam_np.core.ppo import PPOConfig
    config = PPOConfig(num_envs=2, num_steps=16)
    agent = course.make_lunar_agent(1, StaticWeights([1.0]), config, scalar=True)
    assert agent.n_components == 1
    agent.envs.close()
    rollout = course.lunar_rollout(seed=0, n_rollouts=1)
    assert rollout.advantages.shape[1] == 10 == len(rollout.names) == len(rollout.lam)
    assert rollout.ranges.shape == (10, 2) and rollout.steps > 0
    agent, dylam = course.soccer_ddpg_run(seed=0, n_iterations=2, max_steps=50)
    assert agent.n_updates > 0 and len(dylam.history) == agent.n_updates
