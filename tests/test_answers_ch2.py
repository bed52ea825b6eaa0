"""The worked answers of Chapter 2's open exercises (dylam_np/course/answers/ch2.py) run and hold:
each function asserts what its answer claims; here it runs on the notebook's objects, and
the numbers the notebook's answers quote are checked where they are cheap to pin."""
import copy

import numpy as np
import pytest

from dylam_np import theory as T
from dylam_np.course.answers import ch2
from dylam_np.core.nn import MLP


@pytest.fixture(scope="module")
def mdp():
    return T.compose_rewards(T.fig3_mdp(gamma=0.9), [1.0, 0.5])


@pytest.fixture(scope="module")
def theta(mdp):
    return np.random.default_rng(0).normal(size=(mdp.n_states, mdp.n_actions))  # the notebook's


def test_exercise_1_the_baseline_divides_the_variance(mdp, theta, capsys):
    out = ch2.exercise_1(mdp, theta, n_episodes=2000)
    assert out["variance_ratio"] > 3
    assert "the baseline divides the variance by" in capsys.readouterr().out


def test_reinforce_is_unbiased_like_the_library_estimator(mdp, theta):
    g = ch2.reinforce(mdp, theta, np.random.default_rng(3), 4000, np.zeros(mdp.n_states))
    exact = T.policy_gradient(mdp, theta)[0]
    se = g.std(axis=0) / np.sqrt(len(g))
    assert np.all(np.abs(g.mean(axis=0) - exact) <= 4.5 * se + 1e-15)


def test_exercise_2_replay_converges_and_quotes_the_notebooks_numbers(mdp, capsys):
    out = ch2.exercise_2(mdp, show=False)
    text = capsys.readouterr().out
    assert "after 20,000: plain 0.0061, replay 0.0079" in text
    assert "below 0.05 for good from step 900 (plain) and 700 (replay)" in text
    assert ch2.settled(out["steps"], out["plain"], 0.02) == 11_400


def test_exercise_3_only_lambda_1_is_free_of_the_critic(capsys):
    out = ch2.exercise_3()
    assert out[1.0][0] < 1e-9 and abs(out[1.0][1]) < 1e-9
    assert out[0.0][0] > out[0.95][0] > 1.0
    assert "off by -56.13 on average" in capsys.readouterr().out


def test_exercise_appendix_e_the_kl_passes_delta_between_0002_and_0004(capsys):
    pytest.importorskip("Box2D")
    out = ch2.exercise_appendix_e()
    assert out["kl"][1] < 0.01 < out["kl"][2]
    assert "KL growth per doubling of the rate: 3.5, 3.5, 1.0" in capsys.readouterr().out


def test_exercise_4_the_gap_reaches_1_percent_where_the_formula_says(capsys):
    init = np.random.default_rng(1)
    online = MLP([5, 8, 1], "tanh", rng=init)
    target = MLP([5, 8, 1], "tanh", rng=init)
    start = [p.copy() for p in target.params()]
    online_before = copy.deepcopy(online)
    assert ch2.exercise_4(online, start) == {0.005: 919, 0.05: 90}
    assert all(np.array_equal(p, q) for p, q in zip(target.params(), start))   # inputs untouched
    assert all(np.array_equal(p, q) for p, q in zip(online.params(), online_before.params()))
    assert "n is about 4.6 / tau_P" in capsys.readouterr().out
