"""Wrappers that adapt our vector-reward environments to tools that want a scalar reward."""
import gymnasium as gym
import numpy as np


class ScalarizeReward(gym.Wrapper):
    """Return ``weights @ r`` instead of the vector reward ``r`` (default: sum of components).

    Gymnasium's ``check_env`` and most off-the-shelf agents expect a scalar reward; this is
    the composed reward ``sum_i lambda_i r_i`` of Section 4.1 with ``lambda = weights``.
    The vector is kept in ``info["vector_reward"]``.
    """

    def __init__(self, env, weights=None):
        super().__init__(env)
        dim = int(env.unwrapped.reward_dim)
        w = np.ones(dim) if weights is None else np.asarray(weights, dtype=np.float64)
        if w.shape != (dim,) or not np.all(np.isfinite(w)):
            raise ValueError(f"weights must be {dim} finite numbers, got {weights!r}")
        self.weights = w

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info, vector_reward=np.asarray(reward))
        return obs, float(self.weights @ np.asarray(reward)), terminated, truncated, info


class OriginalReward(gym.Wrapper):
    """Train on the environment's own scalar reward, as a vector of length 1.

    This is the thesis's baseline, "plain PPO on the original Gymnasium reward": the reward
    becomes ``[info["original_reward"]]`` (or the sum of the components where the env has
    no original reward), and the component vector moves to ``info["vector_reward"]`` so the
    components are still logged.
    """

    reward_dim = 1

    def scalar(self, vec, info):
        """The reward trained on: the environment's original one (else the components' sum)."""
        return float(info["original_reward"]) if "original_reward" in info else float(vec.sum())

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        vec = np.asarray(reward, dtype=np.float64)
        scalar = self.scalar(vec, info)
        info = dict(info, vector_reward=vec)
        return obs, np.array([scalar]), terminated, truncated, info


class SummedReward(OriginalReward):
    """Train on the sum of the reward components, as a vector of length 1.

    Plain PPO on the very reward DyLam splits: ``sum_i r_i`` with every weight 1, so a run
    of it differs from static weights and DyLam only in how the components are weighted,
    not in which reward is learned (Gymnasium's Lunar Lander reward is not a sum of
    LunarLanderStrat's components). The components stay in ``info["vector_reward"]`` and
    the original reward, where the environment has one, in ``info["original_reward"]``.
    """

    def scalar(self, vec, info):
        return float(vec.sum())
