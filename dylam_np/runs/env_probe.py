"""What the command line learns from an environment before a run: ``probe_env`` makes one
to read its reward layout (``reward_dim``, names, declared DyLam ranges), its spaces (and so
the algorithm, ``algo_for_spaces``) and which info key flags success;
``make_env_fn`` is the picklable factory of the training environments. An environment of an
optional package that is not installed is refused with the command that installs it.
"""
import numpy as np

from .errors import UsageError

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
    (``algo_for_spaces``); UsageError if it can't."""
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


def algo_for_spaces(obs, act):
    """``{"algo", "obs_dim", "n_out"}``: "ppo" for a Discrete action space (from 0) of
    ``n_out`` >= 2 actions, "ddpg" for a 1-D float Box of finite bounds and ``n_out`` dimensions;
    ``ValueError`` ("the action space ...") for spaces the agents cannot take. The
    networks read an observation as a flat array of numbers: a Box, MultiBinary,
    MultiDiscrete, or Discrete (its index), of one number at least; DDPG needs it 1-D
    (``DDPG.__init__``). Tuple, Dict, Text and Graph are refused."""
    from gymnasium import spaces
    if isinstance(act, spaces.Discrete):
        if act.n < 2:
            raise ValueError(f"the action space {act}: one action leaves PPO nothing to learn")
        if act.start != 0:
            raise ValueError(f"the action space {act}, which starts at {act.start}; PPO's "
                             "actions are 0, ..., n - 1")
        algo = "ppo"
    elif isinstance(act, spaces.Box) and len(act.shape) == 1 and act.shape[0] >= 1:
        if not np.issubdtype(act.dtype, np.floating):
            raise ValueError(f"the action space {act}; DDPG's actions are real numbers")
        if not (np.isfinite(act.low).all() and np.isfinite(act.high).all()):
            raise ValueError(f"the action space {act}; DDPG needs finite bounds to scale its "
                             "tanh output to")
        algo = "ddpg"
    else:
        raise ValueError(f"the action space {act}, which this project does not train (need "
                         "Discrete for PPO or a 1-D Box for DDPG)")
    arrays = (spaces.Box, spaces.Discrete, spaces.MultiDiscrete, spaces.MultiBinary)
    if (not isinstance(obs, arrays) or int(np.prod(obs.shape)) < 1
            or (algo == "ddpg" and len(obs.shape) != 1)):
        need = "a 1-D array" if algo == "ddpg" else "an array of one number or more"
        raise ValueError(f"the observation space {obs}; {algo.upper()} reads {need} "
                         "(gymnasium.wrappers.FlattenObservation flattens Tuple, Dict and Box)")
    return {"algo": algo, "obs_dim": int(np.prod(obs.shape)),
            "n_out": int(act.n if algo == "ppo" else act.shape[0])}
