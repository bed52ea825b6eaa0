"""Vector environments whose reward is a vector: ``step`` returns rewards of shape ``[K, N]``.

Gymnasium's ``SyncVectorEnv`` keeps rewards in a ``[K]`` array, so it cannot carry a
vector reward; ``VectorRewardSyncEnv`` only widens that array to ``[K, N]`` and keeps
Gymnasium's default *next-step* autoreset (see ``dylam_np/core/buffers.py``).

Why not ``AsyncVectorEnv``: on this project's 2-core reference machine it steps four Lunar
Landers about 6x *slower* than ``SyncVectorEnv`` (``benchmarks/throughput.py`` prints both),
because a pipe round trip per step costs far more than a 30-microsecond Box2D step, and the
learner needs a core of its own anyway.
"""
import gymnasium as gym
import numpy as np


def reward_dim(env):
    """Length of an environment's reward vector, or ``None`` for a scalar reward."""
    u = env.unwrapped
    dim = getattr(u, "reward_dim", None)
    if dim is None and getattr(u, "reward_space", None) is not None:
        dim = int(np.prod(u.reward_space.shape))
    return None if dim is None else int(dim)


class VectorRewardSyncEnv(gym.vector.SyncVectorEnv):
    """``SyncVectorEnv`` with a ``[K, N]`` reward buffer (N = the sub-envs' reward length)."""

    def __init__(self, env_fns, n_components, **kwargs):
        super().__init__(env_fns, **kwargs)
        self._rewards = np.zeros((self.num_envs, int(n_components)), dtype=np.float64)


def make_vector_env(make_env, num_envs, n_components):
    """``num_envs`` copies of ``make_env()`` stepping together, rewards ``[K, N]``."""
    return VectorRewardSyncEnv([make_env] * int(num_envs), n_components)
