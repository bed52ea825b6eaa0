"""Scripted policies for ``check_env --policy`` tests: one of the observation, one of the env
and the observation, one that raises, and ones whose actions are not in the action space."""
import numpy as np


def first_action(obs):
    return 0


def first_action_of_env(env, obs):
    return env.action_space.start if hasattr(env.action_space, "start") else 0


def raises(obs):
    raise RuntimeError("no policy here")


def out_of_range(obs):
    return 7  # not an action of a Discrete(2) or Discrete(4)


def a_string(obs):
    return "left"


def not_finite(obs):
    return np.array([np.nan], dtype=np.float32)


def wrong_shape(obs):
    return np.zeros(5, dtype=np.float32)
