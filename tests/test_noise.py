"""Tests of dylam_np/core/noise.py: the Ornstein-Uhlenbeck process and Table 2's sigma schedule."""
import numpy as np
import pytest

from dylam_np.core.noise import OrnsteinUhlenbeckNoise, SigmaSchedule


def test_noise_free_process_decays_geometrically_to_mu():
    # with sigma = 0 the recursion is x_t - mu = (1 - theta)^t (x_0 - mu), exactly
    noise = OrnsteinUhlenbeckNoise((2, 3), theta=0.15, sigma=0.0, mu=0.5,
                                   rng=np.random.default_rng(0))
    noise.x[...] = np.array([[3.0, -1.0, 0.5], [2.0, 0.0, 10.0]])
    x0 = noise.x.copy()
    for t in range(1, 21):
        x = noise.sample()
        np.testing.assert_allclose(x, 0.5 + (x0 - 0.5) * 0.85 ** t, rtol=1e-12, atol=1e-14)


def test_stationary_variance_mean_and_autocorrelation():
    theta, sigma, mu = 0.15, 0.5, 0.3
    noise = OrnsteinUhlenbeckNoise((4000, 1), theta=theta, sigma=sigma, mu=mu,
                                   rng=np.random.default_rng(1))
    for _ in range(200):  # from x0 = mu the variance is v (1 - (1-theta)^(2t)): 0.85^400 ~ 0
        noise.sample()
    xs = np.stack([noise.sample() for _ in range(300)])[..., 0]  # (time, stream)
    v = sigma ** 2 / (1.0 - (1.0 - theta) ** 2)  # 0.9009...
    assert noise.stationary_std == pytest.approx(np.sqrt(v))
    assert xs.var() == pytest.approx(v, rel=0.03)
    assert xs.mean() == pytest.approx(mu, abs=0.03)
    centred = xs - mu
    lag1 = np.mean(centred[1:] * centred[:-1]) / np.mean(centred * centred)
    assert lag1 == pytest.approx(1.0 - theta, abs=0.01)


def test_mean_reversion_in_expectation():
    noise = OrnsteinUhlenbeckNoise((20000, 1), theta=0.15, sigma=0.8,
                                   rng=np.random.default_rng(2))
    noise.x[...] = 4.0
    for _ in range(10):
        x = noise.sample()
    # E[x_10] = 4 * 0.85^10 = 0.787; the spread after 10 steps is below 1.3
    assert x.mean() == pytest.approx(4.0 * 0.85 ** 10, abs=0.03)


def test_reset_restarts_only_the_chosen_envs():
    noise = OrnsteinUhlenbeckNoise((4, 2), theta=0.15, sigma=1.0, mu=0.2,
                                   rng=np.random.default_rng(3))
    for _ in range(5):
        noise.sample()
    before = noise.x.copy()
    noise.reset(np.array([False, True, False, True]))
    np.testing.assert_array_equal(noise.x[[1, 3]], 0.2)
    np.testing.assert_array_equal(noise.x[[0, 2]], before[[0, 2]])
    noise.reset([0])
    np.testing.assert_array_equal(noise.x[0], 0.2)
    np.testing.assert_array_equal(noise.x[2], before[2])
    noise.reset()
    np.testing.assert_array_equal(noise.x, 0.2)


def test_seeded_and_state_dict_round_trip():
    a = OrnsteinUhlenbeckNoise((3, 2), rng=np.random.default_rng(7))
    b = OrnsteinUhlenbeckNoise((3, 2), rng=np.random.default_rng(7))
    for _ in range(10):
        np.testing.assert_array_equal(a.sample(), b.sample())
    state = a.state_dict()
    expected = [a.sample() for _ in range(5)]
    c = OrnsteinUhlenbeckNoise((3, 2), sigma=0.1, rng=np.random.default_rng(99))
    c.load_state_dict(state)
    assert c.sigma == 0.8
    for e in expected:
        np.testing.assert_array_equal(c.sample(), e)


@pytest.mark.parametrize("n_updates, sigma", [
    (0, 0.8), (2999, 0.8), (3000, 0.8 * 0.99), (5999, 0.8 * 0.99), (6000, 0.8 * 0.99 ** 2),
    (166 * 3000, 0.8 * 0.99 ** 166),   # 0.15085: the last value above the floor
    (167 * 3000, 0.15),                # 0.8 * 0.99^167 = 0.1493 is clipped to the floor
    (10 ** 8, 0.15),
])
def test_table2_sigma_schedule(n_updates, sigma):
    assert SigmaSchedule()(n_updates) == pytest.approx(sigma, rel=1e-12)


def test_schedule_is_monotone_and_validates():
    schedule = SigmaSchedule(sigma_init=1.0, decay=0.5, every=10, sigma_min=0.2)
    values = [schedule(n) for n in range(0, 100)]
    assert values[:10] == [1.0] * 10 and values[10] == 0.5 and values[20] == 0.25
    assert min(values) == 0.2 and all(x >= y for x, y in zip(values, values[1:]))
    with pytest.raises(ValueError):
        SigmaSchedule(sigma_min=1.0)
    with pytest.raises(ValueError):
        SigmaSchedule(every=0)
