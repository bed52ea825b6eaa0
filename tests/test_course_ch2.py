"""Tests of dylam_np/course/ch2.py: Chapter 2's figures draw the data they are given (read
back from the drawn lines, not from pixels), and its PPO experiment measures what it says."""
import numpy as np
import pytest

from dylam_np import theory as T
from dylam_np.course import ch2 as course
from dylam_np.figures.notebook import drawn
from dylam_np.runs.run_plots import check_drawn


@pytest.fixture(scope="module")
def mdp():
    return T.compose_rewards(T.fig3_mdp(gamma=0.9), [1.0, 0.5])


def test_fig3_draws_one_arrow_per_transition_with_its_probability(mdp):
    fig = check_drawn(course.draw_fig3(mdp))
    ax = fig.axes[0]
    arrows = [p for p in ax.patches if type(p).__name__ == "FancyArrowPatch"]
    live = mdp.n_states - 1
    assert len(arrows) == int(np.count_nonzero(mdp.P[:live]))
    labels = [t.get_text() for t in ax.texts]
    assert "0.6, r=1" in labels and "0.6, r=0.5" in labels   # the two paying transitions
    assert set(mdp.state_names) <= set(labels)


def test_fig3_transitions_lists_every_drawn_arrow_with_its_direction(mdp):
    table = course.fig3_transitions(mdp)
    live = mdp.n_states - 1
    assert len(table.rows) == int(np.count_nonzero(mdp.P[:live]))
    names = list(mdp.state_names)
    for frm, act, to, prob, reward in table.rows:
        s, a, s2 = names.index(frm), int(act[1:]), names.index(to)
        assert mdp.P[s, a, s2] > 0 and float(prob) == pytest.approx(mdp.P[s, a, s2], abs=0.05)
        assert float(reward) == pytest.approx(mdp.R[0, s, a, s2])

def test_running_means_and_q_learning_figures_draw_their_data(mdp):
    running = {0: np.array([1.0, 0.5, 0.6]), 1: np.array([0.2, 0.4, 0.7])}
    fig = course.plot_running_means(running, np.array([0.6, 0.7, 0.0, 0.0]), mdp.state_names)
    curves = drawn(check_drawn(fig))
    np.testing.assert_array_equal(curves["mean of n sampled returns from S1"][1], running[1])

    Q_star = T.value_iteration(mdp)[1]
    live = ~mdp.terminal
    history = np.stack([Q_star + 0.1, Q_star + 0.01])
    errors = {"plain": course.q_errors(history, Q_star, live)}
    np.testing.assert_allclose(errors["plain"], [0.1, 0.01])
    fig = check_drawn(course.plot_q_learning(np.array([100, 200]), errors, Q_star, Q_star + 0.01,
                                             live, mdp.state_names))
    np.testing.assert_allclose(drawn(fig, 0)["plain"][1], [0.1, 0.01])
    bars = [p.get_height() for p in fig.axes[1].patches]
    np.testing.assert_allclose(bars[:6], Q_star[live].ravel())   # Q* first, then the learned table
    assert fig.axes[1].get_legend().get_texts()[1].get_text() == "Q-learning, 0k steps"


def test_the_other_figures_draw_their_data():
    J = np.array([0.5, 0.6, 0.7])
    np.testing.assert_array_equal(drawn(course.plot_gradient_ascent(J, 0.8))[r"$J(\theta_t)$"][1], J)
    ns, err = np.array([16, 64, 256]), np.array([1.0, 0.5, 0.25])
    curves = drawn(course.plot_estimator_error(ns, err, 8))
    np.testing.assert_allclose(curves[r"$\propto 1/\sqrt{n}$"][1], err)   # exactly 1/sqrt(n) here
    gap = 2.0 * 0.9 ** np.arange(1, 6)
    curves = drawn(course.plot_soft_update(gap, 2.0, 0.1))
    np.testing.assert_allclose(curves[r"$(1-\tau_{\mathrm{P}})^n\,|w'_0 - w|$"][1], gap)
    weights = drawn(course.plot_gae_weights(0.99, lambdas=(0.5,), horizon=3))
    np.testing.assert_allclose(weights[r"$\lambda_{GAE} = 0.5$"][1], [1.0, 0.495, 0.495 ** 2])
    kl = drawn(course.plot_kl({"a": np.array([1e-3, 2e-3])}))
    np.testing.assert_allclose(kl["a"][1], [1e-3, 2e-3])


def test_the_clipped_objective_is_min_of_the_two_terms():
    fig = check_drawn(course.plot_clipped_objective(0.2))
    for ax, adv in zip(fig.axes, (1.0, -1.0)):
        r, L = drawn(fig, fig.axes.index(ax))[r"$L^{CLIP}$ (Eq. 2.14)"]
        np.testing.assert_allclose(L, np.minimum(r * adv, np.clip(r, 0.8, 1.2) * adv))


def test_param_gap_is_the_largest_parameter_difference():
    from dylam_np.core.nn import MLP
    a = MLP([2, 3, 1], "tanh", rng=np.random.default_rng(0))
    b = MLP([2, 3, 1], "tanh", rng=np.random.default_rng(1))
    assert course.param_gap(a, b) == max(np.abs(p - q).max() for p, q in zip(a.params(), b.params()))
    assert course.param_gap(a, a) == 0


def test_kl_under_ppo_epochs_starts_from_the_same_rollout_and_grows_without_the_clip():
    pytest.importorskip("Box2D")
    clipped = course.kl_under_ppo_epochs(0.2, n_epochs=3, num_steps=32)
    free = course.kl_under_ppo_epochs(np.inf, n_epochs=3, num_steps=32)
    np.testing.assert_array_equal(clipped.p_old, free.p_old)      # same seed: same net, same rollout
    assert clipped.kl.shape == (3,) and np.all(clipped.kl > 0) and np.all(np.diff(free.kl) > 0)
    assert free.kl[-1] >= clipped.kl[-1] and 0.0 <= clipped.clipfrac <= 1.0
    np.testing.assert_allclose(T.kl_divergence(free.p_old, free.p_new).mean(), free.kl[-1])
    again = course.kl_under_ppo_epochs(0.2, n_epochs=2, num_steps=32)
    np.testing.assert_array_equal(again.kl, clipped.kl[:2])       # seeded: the same numbers
