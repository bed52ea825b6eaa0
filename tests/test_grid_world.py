"""Tests of envs/grid_world.py: the Gymnasium env agrees with theory.grid_world_fig5 (Fig. 5)."""
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401  (registers dylam/GridWorld-v0)
from dylam_np import theory
from envs.grid_world import GridWorld
from envs.wrappers import ScalarizeReward

UP, RIGHT, DOWN, LEFT = range(4)


@pytest.mark.parametrize("slip", [0.0, 0.3])
def test_check_env_passes_on_the_scalarized_env(slip):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(ScalarizeReward(GridWorld(slip=slip)), skip_render_check=True)
    # The only expected warning is check_env's note that it was given a wrapped env.
    assert [str(w.message) for w in caught if "different from the unwrapped" not in str(w.message)] == []


def test_vector_reward_attributes():
    env = GridWorld()
    assert env.reward_dim == 2 and env.reward_names == ("X", "Y")
    assert isinstance(env.reward_space, gym.spaces.Box) and env.reward_space.shape == (2,)
    assert env.reward_space.dtype == np.float64
    np.testing.assert_array_equal(env.reward_ranges, [[0.0, 1.0], [0.0, 1.0]])
    assert env.reward_ranges.shape == (2, 2)
    assert env.observation_space == gym.spaces.Discrete(21)
    assert env.action_space == gym.spaces.Discrete(4)
    obs, _ = env.reset(seed=0)
    _, reward, *_ = env.step(RIGHT)
    assert reward.dtype == np.float64 and reward.shape == (2,) and env.reward_space.contains(reward)


def test_every_transition_and_reward_agrees_with_the_tabular_mdp():
    mdp = theory.grid_world_fig5()
    env = GridWorld()
    for s in range(mdp.n_states):
        for a in range(mdp.n_actions):
            env.reset(options={"state": s})
            s_next, reward, terminated, truncated, _ = env.step(a)
            assert mdp.P[s, a, s_next] == 1.0, (s, a, s_next)  # deterministic, same successor
            np.testing.assert_array_equal(reward, mdp.R[:, s, a, s_next])
            assert terminated == bool(mdp.terminal[s_next]) and not truncated


def test_slippery_transitions_match_the_tabular_mdp_in_frequency():
    slip = 0.4
    mdp = theory.grid_world_fig5(slip=slip)
    env = GridWorld(slip=slip)
    env.reset(seed=123)
    n = 2000
    for s in (0, 7, 16):  # a corner, a cell next to walls, the start
        for a in range(4):
            counts = np.zeros(mdp.n_states)
            for _ in range(n):
                env.reset(options={"state": s})
                counts[env.step(a)[0]] += 1
            p = mdp.P[s, a]
            # 5 binomial standard errors (plus a floor for p = 0 cells, which must stay at 0).
            assert np.all(np.abs(counts / n - p) <= 5 * np.sqrt(p * (1 - p) / n) + 1e-12), (s, a)


def test_reaching_the_goal_terminates_with_return_1_1():
    env = gym.make("dylam/GridWorld-v0")
    obs, _ = env.reset(seed=0)
    assert obs == theory.grid_cells()[1]  # the start "S"
    episode_return = np.zeros(2)
    for t, a in enumerate([RIGHT] * 4 + [UP] * 4):  # along y = 0, then up x = 4
        obs, reward, terminated, truncated, _ = env.step(a)
        episode_return += reward
        assert terminated == (t == 7) and not truncated
    assert obs == theory.grid_cells()[2]  # the goal "G"
    np.testing.assert_allclose(episode_return, [1.0, 1.0], atol=1e-12)


def test_time_limit_truncates_after_100_steps_and_returns_stay_in_range():
    env = gym.make("dylam/GridWorld-v0")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    episode_return, steps = np.zeros(2), 0
    while True:
        _, reward, terminated, truncated, _ = env.step(int(rng.choice([DOWN, LEFT, UP])))
        episode_return += reward
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 100
    ranges = env.unwrapped.reward_ranges
    assert np.all((ranges[:, 0] - 1e-12 <= episode_return) & (episode_return <= ranges[:, 1] + 1e-12))


def test_invalid_arguments_name_the_bad_value():
    with pytest.raises(ValueError, match=r"slip=2"):
        GridWorld(slip=2)
    with pytest.raises(ValueError, match=r"got 99"):
        GridWorld().reset(options={"state": 99})
    env = GridWorld()
    env.reset()
    with pytest.raises(ValueError, match=r"got 4"):
        env.step(4)


def test_ansi_render_shows_the_agent():
    env = GridWorld(render_mode="ansi")
    env.reset()
    assert env.render().splitlines() == ["....G", ".#.#.", ".#...", "...#.", "A...."]
