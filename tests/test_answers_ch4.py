"""The worked answers of Chapter 4's open exercises (dylam_np/course/answers/ch4.py) run and hold:
each function asserts what its answer claims; here they run as the notebook calls them, and
the iterations and numbers the notebook's answers quote are pinned."""
import numpy as np
import pytest

from dylam_np.course.answers import ch4
from dylam_np.course.ch4 import first_reaching


def test_the_answers_rerun_the_notebooks_loop():
    assert ch4.LOOP == dict(n_iterations=400, step_size=3.0, n_episodes=10)
    assert first_reaching(ch4.dylam_loop().expected_returns).tolist() == [26, 71, 135]


def test_exercise_1_a_negative_weight_unlearns_the_skill():
    negative = ch4.exercise_1()
    assert negative.expected_returns[-1, 2] < negative.expected_returns[0, 2]


def test_exercise_2_longer_streams_bring_the_uncertain_column_to_the_prediction():
    from dylam_np.core.gradcheck import numerical_grad
    from dylam_np.theory import dylam_gap_study, fig3_mdp, policy_gradient, smoothed_return_noise
    from dylam_np.weighting import dynamic_weights, inverse_score
    theta = np.zeros((4, 2))
    theta[:, 0] = 1.0
    study = dylam_gap_study(theta=theta, queue_lens=(1, 3, 10, 30), taus=(0.0, 0.5, 0.9, 0.98),
                            n_updates=300, n_seeds=4, burn_in=300, seed=0)
    expected = study.expected_returns.copy()   # the notebook's prediction, step 5
    D = np.array([numerical_grad(lambda: dynamic_weights(inverse_score(expected, 0.0, 1.0))[i], expected)
                  for i in range(2)])
    grads = policy_gradient(fig3_mdp(), theta).reshape(2, -1)
    c = np.sqrt(2 / np.pi) * np.sqrt(expected[0] * (1 - expected[0])) * np.linalg.norm(
        (D @ np.array([1.0, -1.0])) @ grads)
    predicted = np.array([[c * smoothed_return_noise(E, tau) for tau in study.taus]
                          for E in study.queue_lens])
    after = ch4.exercise_2(study, predicted, theta)
    assert np.all(np.abs(after - 1) < 0.1)


def test_exercise_3_the_printed_minus_eps_changes_nothing_in_the_loop(capsys):
    typo = ch4.exercise_3()
    assert first_reaching(typo.expected_returns).tolist() == [26, 71, 135]
    assert "56 times eps" in capsys.readouterr().out


def test_exercise_4_joint_normalisation_breaks_the_equivalence():
    pytest.importorskip("Box2D")
    from dylam_np.course.ch4 import toy_minibatch
    from dylam_np.core.nn import MLP
    rng = np.random.default_rng(0)
    lam10 = rng.dirichlet(np.ones(10))
    actor = MLP([8, 64, 64, 4], "tanh", rng=np.random.default_rng(1))
    mb, mb1 = toy_minibatch(actor, lam10, rng)
    loss10, loss1 = ch4.exercise_4(mb, mb1, lam10)
    assert loss10 != loss1
