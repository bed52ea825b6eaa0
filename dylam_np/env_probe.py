"""What the command line learns from an environment before a run: ``probe_env`` makes one
to read its reward layout (``reward_dim``, names, declared DyLam ranges), its spaces (and so
the algorithm, ``validation.algo_for_spaces``) and which info key flags success;
``make_env_fn`` is the picklable factory of the training environments. An environment of an
optional package that is not installed is refused with the command that installs it.
"""
import numpy as np

from .errors import UsageError
from .validation import algo_for_spaces

SUCCESS_KEYS = ("landed", "goal")
#: Optional packages of environments, and the command that installs each.
INSTALL_HINTS = {"mo_gymnasium": "pip install -r requirements-mo.txt"}


def make_env_fn(env_id, scalar=None):
    """A picklable factory for one training environment. ``scalar``: None trains on the
    reward vector; ``"original"`` on the environment's original reward
    (``envs.wrappers.OriginalReward``), ``"sum"`` on the sum of its components
    (``envs.wrappers.SummedReward``)."""
    if scalar not in (None, "original", "sum"):
        raise ValueError(f"scalar must be None, 'original' or 'sum', got {scalar!r}")

    def make():
        import gymnasium as gym
        import envs  # noqa: F401  (registers dylam/ environments)
        from envs.wrappers import OriginalReward, SummedReward
        env = gym.make(env_id)
        if scalar == "original":
            return OriginalReward(env)
        return SummedReward(env) if scalar == "sum" else env
    return make


def _install_hint(env_id):
    """``"; install it with: ..."`` when ``env_id`` names an optional package that is missing."""
    import importlib
    root = env_id.split(":")[0].split(".")[0] if ":" in env_id else None
    if root not in INSTALL_HINTS:
        return ""
    try:
        importlib.import_module(root)
    except ImportError:
        return f"; install it with: {INSTALL_HINTS[root]}"
    return ""


def probe_env(env_id):
    """Make one env to learn its reward layout, its spaces and so the algorithm
    (``validation.algo_for_spaces``); UsageError if it can't."""
    import gymnasium as gym
    import envs  # noqa: F401
    from envs.vector import reward_dim
    try:
        env = gym.make(env_id)
    except (gym.error.Error, ImportError, AttributeError) as e:
        raise UsageError(f"unknown environment {env_id!r}: {e}{_install_hint(env_id)}")
    except Exception as e:  # a registered env that fails to build
        raise UsageError(f"environment {env_id!r} could not be made: {type(e).__name__}: {e}")
    u = env.unwrapped
    dim = reward_dim(env)
    try:
        spaces = algo_for_spaces(env.observation_space, env.action_space)
    except ValueError as e:
        raise UsageError(f"environment {env_id!r} has {e}")
    try:  # one step tells which info key flags success: "landed" (Lunar Lander), "goal" (soccer)
        env.reset(seed=0)
        step_info = env.step(env.action_space.sample())[4]
    except Exception as e:
        raise UsageError(f"environment {env_id!r} failed its first reset and step: "
                         f"{type(e).__name__}: {e}")
    info = {
        "reward_dim": dim,
        "reward_names": list(getattr(u, "reward_names", []) or
                             ([f"r{i}" for i in range(dim)] if dim else [])),
        "reward_ranges": (np.asarray(u.reward_ranges, dtype=float).tolist()
                          if getattr(u, "reward_ranges", None) is not None else None),
        **spaces,  # algo, obs_dim, n_out
        "success_key": next((k for k in SUCCESS_KEYS if k in step_info), None),
    }
    env.close()
    return info
