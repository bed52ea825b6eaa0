"""Tests of envs/lunar_lander_strat.py: the ten reward components of Section 5.1.2.

Every expected number is recomputed here from Gymnasium's observations and the actions
taken, or read from plain ``LunarLander-v3``; nothing is compared with the env's own output.
"""
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.box2d.lunar_lander import heuristic
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401  (registers dylam/*)
from envs.lunar_lander_strat import LunarLanderStrat
from envs.wrappers import ScalarizeReward

ENV_ID = "dylam/LunarLanderStrat-v0"
NAMES = ("X", "Y", "Speed_X", "Speed_Y", "Angle", "Power_X", "Power_Y",
         "Leg_left", "Leg_right", "Land")
# docs/environments.md / thesis Section 5.1.2, typed in again here.
RANGES = [[-1, 0], [-1, 0], [-0.8, -0.03], [-0.5, -0.02], [-1, 0],
          [-1, -0.2], [-1, -0.2], [-1, 1], [-1, 1], [-1, 1]]
LAND = NAMES.index("Land")

# gym.make keeps Gymnasium's passive checker, which warns once that a vector reward is not a
# float; that is the MO-Gymnasium convention, not a fault.
pytestmark = pytest.mark.filterwarnings("ignore:.*reward returned by `step\\(\\)` must be a float")


def expected_phi(obs, action):
    """phi(s) of the nine shaped components, from the observation and the action taken."""
    x, y, vx, vy, angle, _, leg_l, leg_r = np.asarray(obs, dtype=np.float64)
    side = 1.0 if action in (1, 3) else 0.0  # None (reset): no engine fired
    main = 1.0 if action == 2 else 0.0
    return np.array([-abs(x), -abs(y), -abs(vx), -abs(vy), -abs(angle),
                     -side, -main, leg_l, leg_r])


def run_episode(env, policy, seed):
    """Roll one episode; return the reset obs and a list of (action, obs, r, term, trunc, info)."""
    obs, _ = env.reset(seed=seed)
    first, steps, done = obs, [], False
    while not done:
        action = policy(env, obs)
        obs, r, term, trunc, info = env.step(action)
        steps.append((action, obs, r, term, trunc, info))
        done = term or trunc
    return first, steps


def random_policy(seed):
    rng = np.random.default_rng(seed)
    return lambda env, obs: int(rng.integers(4))


def noop(env, obs):
    return 0


def main_engine(env, obs):
    return 2


def lander_heuristic(env, obs):
    return heuristic(env.unwrapped, obs)


def test_registered_with_1000_step_time_limit():
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, LunarLanderStrat)
    assert env.spec.max_episode_steps == 1000
    wrapper, limits = env, []
    while wrapper is not env.unwrapped:
        if isinstance(wrapper, gym.wrappers.TimeLimit):
            limits.append(wrapper._max_episode_steps)
        wrapper = wrapper.env
    assert limits == [1000]
    env.reset(seed=0)
    _, r, _, _, info = env.step(0)
    assert isinstance(r, np.ndarray) and r.shape == (10,) and r.dtype == np.float64
    assert isinstance(info["original_reward"], float) and info["landed"] is False


def test_reward_attributes_match_the_thesis():
    env = gym.make(ENV_ID).unwrapped
    assert env.reward_dim == 10
    assert env.reward_names == NAMES
    assert isinstance(env.reward_ranges, np.ndarray) and env.reward_ranges.shape == (10, 2)
    np.testing.assert_array_equal(env.reward_ranges, RANGES)
    space = env.reward_space
    assert isinstance(space, gym.spaces.Box) and space.shape == (10,)
    assert space.dtype == np.float64
    np.testing.assert_array_equal(space.low, -space.high)
    # Flags and the terminal signal are bounded by 1; that bound is what they can reach.
    np.testing.assert_array_equal(space.high[5:], 1.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_components_are_potential_differences(seed):
    """r_t[:9] == phi(s_t) - phi(s_{t-1}), first step against the reset observation."""
    env = LunarLanderStrat()
    policy = random_policy(seed)
    for episode in range(3):  # several episodes on one env: reset must re-take phi(s_0)
        first, steps = run_episode(env, policy, seed=100 * seed + episode)
        prev_obs, prev_action = first, None
        for action, obs, r, _, _, _ in steps:
            expected = expected_phi(obs, action) - expected_phi(prev_obs, prev_action)
            np.testing.assert_allclose(r[:9], expected, rtol=0, atol=1e-12)
            prev_obs, prev_action = obs, action
        actions = {s[0] for s in steps}
        assert actions == {0, 1, 2, 3}  # every engine branch was exercised


def check_land(steps):
    """Land in {-1, 0, 1}, nonzero exactly on the terminal step; ``landed`` matches it."""
    lands = np.array([s[2][LAND] for s in steps])
    terms = np.array([s[3] for s in steps])
    assert set(lands) <= {-1.0, 0.0, 1.0}
    np.testing.assert_array_equal(lands != 0, terms)
    for _, _, r, term, _, info in steps:
        assert isinstance(info["landed"], bool)
        assert info["landed"] == (r[LAND] == 1.0)
        if term:
            # Gymnasium *replaces* a terminal step's reward by exactly -100 (crash, off
            # screen) or +100 (at rest), so its sign is the termination cause.
            assert info["original_reward"] == 100.0 * r[LAND]
    return lands[-1]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_land_minus_one_on_crash(seed):
    env = LunarLanderStrat()
    _, steps = run_episode(env, noop, seed)  # falling freely ends with the body on the ground
    assert steps[-1][3] and env.game_over
    assert check_land(steps) == -1.0


def test_land_minus_one_on_leaving_the_screen():
    env = LunarLanderStrat()
    _, steps = run_episode(env, main_engine, seed=0)  # tilts and flies off sideways
    assert steps[-1][3] and not env.game_over and abs(steps[-1][1][0]) >= 1.0
    assert check_land(steps) == -1.0


@pytest.mark.parametrize("seed", [0, 1])
def test_land_plus_one_at_rest(seed):
    env = LunarLanderStrat()
    _, steps = run_episode(env, lander_heuristic, seed)  # Gymnasium's landing controller
    assert steps[-1][3] and not env.lander.awake
    assert check_land(steps) == 1.0
    assert steps[-1][5]["landed"] is True


@pytest.mark.parametrize("seed", [3, 4, 5, 6])
def test_land_on_random_episodes(seed):
    env = gym.make(ENV_ID)
    _, steps = run_episode(env, random_policy(seed), seed)
    check_land(steps)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_original_reward_is_gymnasiums(seed):
    """Same seed and actions: identical observations and scalar rewards, step by step."""
    strat, plain = gym.make(ENV_ID), gym.make("LunarLander-v3")
    rng = np.random.default_rng(seed)
    obs_s, _ = strat.reset(seed=seed)
    obs_p, _ = plain.reset(seed=seed)
    np.testing.assert_array_equal(obs_s, obs_p)
    total_s = total_p = 0.0
    done = False
    while not done:
        action = int(rng.integers(4))
        obs_s, _, term_s, trunc_s, info = strat.step(action)
        obs_p, r_p, term_p, trunc_p, _ = plain.step(action)
        np.testing.assert_array_equal(obs_s, obs_p)
        assert (term_s, trunc_s) == (term_p, trunc_p)
        assert isinstance(info["original_reward"], float)
        assert info["original_reward"] == float(r_p)
        total_s += info["original_reward"]
        total_p += r_p
        done = term_p or trunc_p
    assert abs(total_s - total_p) <= 1e-12


def test_time_limit_truncation_gives_land_zero():
    env = gym.make(ENV_ID, max_episode_steps=20)
    _, steps = run_episode(env, lander_heuristic, seed=0)  # still high in the air at step 20
    assert len(steps) == 20
    action, obs, r, term, trunc, info = steps[-1]
    assert trunc and not term
    assert r[LAND] == 0.0 and info["landed"] is False
    assert all(s[2][LAND] == 0.0 for s in steps)


def test_check_env_passes_on_scalarised_env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # check_env may warn (e.g. obs outside its Box); no raise
        check_env(ScalarizeReward(LunarLanderStrat()))


def test_reward_space_contains_observed_rewards():
    env = LunarLanderStrat()
    space = env.reward_space
    policies = [random_policy(0), noop, main_engine, lander_heuristic]
    for seed, policy in enumerate(policies):
        _, steps = run_episode(env, policy, seed)
        for s in steps:
            assert space.contains(s[2])


def test_speed_bound_is_box2d_speed_clamp():
    """Box2D caps speed at b2_maxTranslation * FPS = 100 units/s: vx reaches ~20 in obs units."""
    env = LunarLanderStrat()
    space = env.reward_space
    env.reset(seed=0)
    env.lander.linearVelocity = (1e4, 0.0)  # far above the cap
    obs, r, _, _, _ = env.step(0)
    assert 19.9 < abs(obs[2]) and abs(obs[2]) <= space.high[2]  # attained, and not exceeded
    assert space.contains(r) and r[2] < -19.0  # |vx_0| - 20
    env.reset(seed=0)
    env.lander.linearVelocity = (0.0, -1e4)
    obs, r, _, _, _ = env.step(0)
    assert 13.2 < abs(obs[3]) <= space.high[3]
    assert space.contains(r) and r[3] < -12.0  # |vy_0| - 13.3


def test_pickle_rebuilds_the_same_env():
    env = LunarLanderStrat(gravity=-9.0)
    copy = pickle.loads(pickle.dumps(env))
    assert type(copy) is LunarLanderStrat and copy.gravity == -9.0
    obs_a, _ = env.reset(seed=7)
    obs_b, _ = copy.reset(seed=7)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(env.step(2)[1], copy.step(2)[1])


def test_the_scalar_wrappers_train_on_gymnasiums_reward_or_on_the_components_sum():
    """``--weighting scalar`` learns ``info["original_reward"]``, ``scalar_sum`` the sum of the
    ten components; both keep the components in ``info["vector_reward"]``."""
    from envs.wrappers import OriginalReward, SummedReward
    plain, original, summed = (f(gym.make("dylam/LunarLanderStrat-v0")) for f in
                               (lambda e: e, OriginalReward, SummedReward))
    for env in (plain, original, summed):
        env.reset(seed=4)
        env.action_space.seed(4)
    done = False
    while not done:
        a = plain.action_space.sample()
        _, r, term, trunc, info = plain.step(a)
        _, r_orig, *_, info_orig = original.step(a)
        _, r_sum, *_, info_sum = summed.step(a)
        done = term or trunc
        assert r_orig.shape == r_sum.shape == (1,)
        assert r_orig[0] == info["original_reward"]
        assert r_sum[0] == pytest.approx(sum(r.tolist()), rel=0, abs=1e-12)
        assert np.array_equal(info_orig["vector_reward"], r)
        assert np.array_equal(info_sum["vector_reward"], r)
        assert info_sum["original_reward"] == info["original_reward"]
