"""Tiny vector-reward environments for the command-line tests.

Importing this module registers them, so ``gym.make("tests.toy_envs:ToyVec-v0")`` (the
``module:Name-v0`` form) works from the repository root.
"""
import os

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import register, registry


class ToyWalk(gym.Env):
    """Walk on a line of 9 cells from the middle; reach the right end to win.

    Components: progress to the right (potential difference of x / 4) and a step cost;
    with ``n_components=1`` only the progress. Discrete(2) actions (left/right) or, with
    ``continuous=True``, a Box(1) action whose sign picks the direction.
    """

    metadata = {"render_modes": []}

    def __init__(self, n_components=2, continuous=False, max_steps=30):
        self.n = int(n_components)
        self.reward_dim = self.n
        self.reward_space = gym.spaces.Box(-1.0, 1.0, (self.n,), np.float64)
        self.reward_names = ("progress", "cost")[: self.n]
        self.reward_ranges = np.array([[0.0, 1.0], [-1.0, 0.0]])[: self.n]
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.action_space = (gym.spaces.Box(-1.0, 1.0, (1,), np.float32) if continuous
                             else gym.spaces.Discrete(2))
        self.continuous = continuous
        self.max_steps = max_steps

    def _obs(self):
        return np.array([self.x / 4.0, self.t / self.max_steps, 1.0], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = int(self.np_random.integers(-1, 2))
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        right = float(np.asarray(action).reshape(-1)[0]) > 0 if self.continuous else action == 1
        x_prev = self.x
        slip = self.np_random.random() < 0.1
        self.x = int(np.clip(self.x + ((1 if right else -1) * (-1 if slip else 1)), -4, 4))
        self.t += 1
        reward = np.array([(self.x - x_prev) / 4.0, -1.0 / self.max_steps])[: self.n]
        terminated = self.x == 4
        truncated = self.t >= self.max_steps and not terminated
        info = {"original_reward": float(reward.sum())}
        return self._obs(), reward, terminated, truncated, info


def _register(name, **kwargs):
    if name not in registry:
        register(id=name, entry_point=ToyWalk, kwargs=kwargs, disable_env_checker=True)


_register("ToyVec-v0", n_components=2)
_register("ToyOne-v0", n_components=1)
_register("ToyCont-v0", n_components=2, continuous=True)


class BrokenWalk(ToyWalk):
    """``ToyWalk`` whose second reward component turns NaN at ``nan_after`` steps into its
    life (counted over all its episodes): a user's environment with a bug, which the
    environment variable ``TOY_BROKEN_FIXED=1`` fixes."""

    def __init__(self, nan_after=300, **kwargs):
        super().__init__(**kwargs)
        self.nan_after, self.steps = int(nan_after), 0

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        self.steps += 1
        if self.steps >= self.nan_after and not os.environ.get("TOY_BROKEN_FIXED"):
            reward = reward.copy()
            reward[1] = np.nan
        return obs, reward, terminated, truncated, info


if "ToyBroken-v0" not in registry:
    register(id="ToyBroken-v0", entry_point=BrokenWalk, kwargs={"nan_after": 300},
             disable_env_checker=True)
