"""Scripted policies for ``check_env --policy`` tests: one of the observation, one of the env
and the observation, and one that raises."""


def first_action(obs):
    return 0


def first_action_of_env(env, obs):
    return env.action_space.start if hasattr(env.action_space, "start") else 0


def raises(obs):
    raise RuntimeError("no policy here")
