"""Theorem 4.2.1 (Dynamic lambda Policy Gradient theorem, Eq. 4.8): a numerical study, not a proof.

The theorem claims that the gradient with the moving weights lambda(Rbar_t) is the static-
weight gradient of Theorem 4.1.1 when E >> 1 and tau (R_t - R_{t-1}) ~ 0. With a fixed
policy on Fig. 3's MDP, ``theory.dylam_loop.dylam_gap_study`` runs the real ``DyLam`` update on sampled
episode returns and measures how far lambda_t, and the gradient it gives, are from lambda*, the
weights of the true expected returns. These tests check what the conditions predict, with
seeded streams of episodes (deterministic); the margins were chosen to hold on every one of
several other seeds tried, not only this one.
"""
import math

import numpy as np
import pytest

from dylam_np import theory as T

QUEUE_LENS = (1, 5, 10, 50)
TAUS = (0.0, 0.9, 0.99)


@pytest.fixture(scope="module")
def study():
    """Means over 1000 updates from the first full queue on, 8 streams of episodes."""
    return T.dylam_gap_study(queue_lens=QUEUE_LENS, taus=TAUS, n_updates=1000, n_seeds=8, seed=0)


@pytest.fixture(scope="module")
def steady():
    """The same after 1000 burn-in updates: the start-up transient of Rbar is gone."""
    return T.dylam_gap_study(queue_lens=QUEUE_LENS, taus=TAUS, n_updates=1000, n_seeds=4,
                             burn_in=1000, seed=1)


def test_theorem_4_2_study_puts_zeta_inside_0_1(study):
    """The ranges [0, 1] leave the true returns' zeta in (0, 1): the weights are not clipped.

    The true expected returns (a linear solve in ``expected_episode_return``) are checked
    against the mean of 200,000 sampled episodes, an independent route to the same numbers.
    """
    zeta = 1.0 - study.expected_returns  # Eq. (4.6) with R_min = 0, R_max = 1
    assert np.all((0.2 < zeta) & (zeta < 0.8))
    mdp = T.fig3_mdp()
    theta = np.zeros((mdp.n_states, mdp.n_actions))
    theta[:, 0] = 1.0  # the study's default policy
    sampled = T.sample_episode_returns(mdp, T.softmax_policy(theta),
                                       np.random.default_rng(123), 200_000)
    se = sampled.std(axis=0) / np.sqrt(len(sampled))
    assert np.all(np.abs(sampled.mean(axis=0) - study.expected_returns) < 4 * se)
    assert np.all(study.grad_norms > 0.05)  # both components pull the policy


def _hand_gap(returns, E, lam_star, grads, n_updates):
    """The study's gap for one stream, recomputed with plain Python for tau = 0: Rbar_t is the
    mean of the last E returns, then Eqs. 4.6-4.7 (ranges [0, 1], eps 1e-4) by hand."""
    gaps = []
    for t in range(E - 1, E + n_updates):
        r_bar = [sum(r[i] for r in returns[t - E + 1:t + 1]) / E for i in range(2)]
        g = [math.exp(min(1.0, max(0.0, 1.0 - rb))) - 1.0 for rb in r_bar]
        lam = [x / (sum(g) + 1e-4) for x in g]
        d = [lam[i] - lam_star[i] for i in range(2)]
        vec = [d[0] * grads[0][k] + d[1] * grads[1][k] for k in range(len(grads[0]))]
        gaps.append(math.sqrt(sum(v * v for v in vec)))
    return sum(gaps) / len(gaps)


def test_theorem_4_2_gap_is_what_a_hand_computation_gives():
    """The study's bookkeeping (which updates count, the L2 norm of the gradient gap, the mean
    over streams) against a direct recomputation, for E = 5 and tau = 0 on 2 streams, with
    lambda* from the exact returns by hand too: a gap measured wrongly fails here."""
    small = T.dylam_gap_study(queue_lens=(5,), taus=(0.0,), n_updates=200, n_seeds=2, seed=3)
    mdp = T.fig3_mdp()
    theta = np.zeros((mdp.n_states, mdp.n_actions))
    theta[:, 0] = 1.0
    pi = T.softmax_policy(theta)
    g_star = [math.exp(1.0 - r) - 1.0 for r in small.expected_returns]
    lam_star = [x / (sum(g_star) + 1e-4) for x in g_star]
    np.testing.assert_allclose(small.lam_star, lam_star, rtol=1e-12)
    grads = T.policy_gradient(mdp, theta).reshape(2, -1).tolist()
    by_hand = np.mean([_hand_gap(T.sample_episode_returns(
        mdp, pi, np.random.default_rng([3, k]), 5 + 200).tolist(), 5, lam_star, grads, 200)
        for k in range(2)])
    np.testing.assert_allclose(small.mean_gap[0, 0], by_hand, rtol=1e-9)


def test_theorem_4_2_gap_shrinks_as_the_queue_grows(study):
    gap = study.mean_gap
    for j, tau in enumerate(TAUS[:2]):  # tau = 0 and 0.9: strictly better with every larger E
        assert np.all(np.diff(gap[:, j]) < 0), (tau, gap[:, j])
    # With tau = 0.99 the smoothing already averages ~200 episodes, so in steady state E
    # barely matters (T.smoothed_return_noise: 0.071 at E = 1 vs 0.065 at E = 50); what
    # remains is the start-up transient, whose size is the first queue's error ~ 1/sqrt(E).
    assert gap[-1, 2] < 0.6 * gap[0, 2]


def test_theorem_4_2_gap_shrinks_as_tau_approaches_1(study):
    for e, E in enumerate(QUEUE_LENS):
        assert np.all(np.diff(study.mean_gap[e]) < 0), (E, study.mean_gap[e])
        assert np.all(np.diff(study.mean_distance[e]) < 0), (E, study.mean_distance[e])


def test_theorem_4_2_gap_falls_like_one_over_sqrt_E_without_smoothing(study):
    """With tau = 0, Rbar is the mean of E i.i.d. returns: noise and gap ~ E^(-1/2)."""
    assert -0.6 < study.slope_in_E(0.0) < -0.4


def test_theorem_4_2_steady_gap_is_proportional_to_the_noise_of_rbar(steady):
    """In steady state the gap is (nearly linearly) the noise of Rbar, so mean gap divided by
    the predicted std(Rbar) / std(G) is one constant for every (E, tau).

    The predictions span a factor 15 (1.0 at E = 1, tau = 0 down to 0.065 at E = 50,
    tau = 0.99), so a wrong scaling law misses by factors, not percent. The 25% tolerance is
    the study's own statistical error: at tau = 0.99 lambda is correlated over ~200 updates,
    so 4 x 1000 updates hold only ~20 independent looks (~10% standard error).
    """
    predicted = np.array([[T.smoothed_return_noise(E, tau) for tau in TAUS] for E in QUEUE_LENS])
    ratio = steady.mean_gap / predicted
    assert np.all(np.abs(ratio / np.median(ratio) - 1) < 0.25), ratio


def test_theorem_4_2_fails_without_its_conditions(study):
    """E = 1, tau = 0: lambda follows single episodes, so it jumps and the gradient is off."""
    change, gap = study.mean_change, study.mean_gap
    assert change[0, 0] > 0.5  # on average half of the L1 mass of lambda moves per update
    assert change[-1, -1] < 0.01  # E = 50, tau = 0.99: lambda barely moves
    assert gap[0, 0] > 5 * gap[-1, -1]
