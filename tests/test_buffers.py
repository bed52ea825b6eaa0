"""GAE per component (Eq. 4.12's A_i) against a direct, quadratic-time definition."""
import numpy as np

from dylam_np.core.buffers import RolloutBuffer, gae


def naive_gae(rewards, values, terminated, truncated, valid, gamma, lam):
    """A_t = sum_l (gamma lam)^l delta_{t+l}, summed by hand to the episode's end.

    Written independently of ``gae``: for each valid step, walk forward through the same
    episode (it ends at the first terminated/truncated step, or at the rollout's end) and
    add up the discounted TD errors.
    """
    T, K, N = rewards.shape
    adv = np.zeros_like(rewards)
    for k in range(K):
        for t in range(T):
            if not valid[t, k]:
                continue
            total = np.zeros(N)
            for l, u in enumerate(range(t, T)):
                bootstrap = 0.0 if terminated[u, k] else gamma * values[u + 1, k]
                delta = rewards[u, k] + bootstrap - values[u, k]
                total += (gamma * lam) ** l * delta
                if terminated[u, k] or truncated[u, k]:
                    break
            adv[t, k] = total
    return adv


def random_rollout(rng, T=40, K=3, N=4):
    rewards = rng.normal(size=(T, K, N))
    values = rng.normal(size=(T + 1, K, N))
    ends = rng.random((T, K)) < 0.12
    terminated = ends & (rng.random((T, K)) < 0.5)
    truncated = ends & ~terminated
    valid = np.ones((T, K), dtype=bool)
    valid[1:] = ~(terminated | truncated)[:-1]  # the step after a done is a reset step
    rewards[~valid] = 0.0  # Gymnasium returns reward 0 on the reset step
    return rewards, values, terminated, truncated, valid


def test_gae_matches_direct_sum_per_component():
    rng = np.random.default_rng(0)
    for _ in range(5):
        r, v, term, trunc, valid = random_rollout(rng)
        assert term.any() and trunc.any()
        adv, ret = gae(r, v, term, trunc, valid, 0.99, 0.95)
        expected = naive_gae(r, v, term, trunc, valid, 0.99, 0.95)
        np.testing.assert_allclose(adv, expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ret[valid], (expected + v[:-1])[valid], rtol=1e-12, atol=1e-12)
        assert np.all(adv[~valid] == 0) and np.all(ret[~valid] == 0)


def test_truncation_bootstraps_and_termination_does_not():
    # One env, one component, two steps: truncated at step 0, terminated at step 1 (after a
    # reset step would come in between in practice; here both are valid on purpose).
    r = np.array([[[1.0]], [[2.0]]])
    v = np.array([[[0.5]], [[0.25]], [[4.0]]])
    valid = np.ones((2, 1), dtype=bool)
    adv, _ = gae(r, v, np.array([[False], [True]]), np.array([[True], [False]]), valid, 0.9, 0.8)
    assert adv[0, 0, 0] == 1.0 + 0.9 * 0.25 - 0.5  # bootstrapped from V(s_1), no continuation
    assert adv[1, 0, 0] == 2.0 - 0.25  # terminal: no bootstrap from V(s_2) = 4


def test_gae_is_linear_in_the_components():
    """Weighted per-component GAE equals GAE of the composed reward and values (Thm 4.1)."""
    rng = np.random.default_rng(1)
    r, v, term, trunc, valid = random_rollout(rng, N=5)
    lam = rng.random(5)
    adv, _ = gae(r, v, term, trunc, valid, 0.99, 0.95)
    adv_c, _ = gae((r @ lam)[..., None], (v @ lam)[..., None], term, trunc, valid, 0.99, 0.95)
    np.testing.assert_allclose(adv @ lam, adv_c[..., 0], rtol=1e-12, atol=1e-12)


def test_flat_valid_drops_reset_steps():
    buf = RolloutBuffer(4, 2, 3, 2)
    buf.valid[:] = np.array([[1, 1], [0, 1], [1, 0], [1, 1]], dtype=bool)
    buf.actions[:] = np.arange(8).reshape(4, 2)
    data = buf.flat_valid(np.zeros((4, 2, 2)), np.zeros((4, 2, 2)))
    assert data["actions"].tolist() == [0, 1, 3, 4, 6, 7]
    assert data["obs"].shape == (6, 3) and data["advantages"].shape == (6, 2)
