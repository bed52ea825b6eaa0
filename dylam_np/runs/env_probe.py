"""What the command line learns from an environment before a run: ``probe_env`` makes one
to read its reward layout (``reward_dim``, names, declared DyLam ranges), its spaces (and so
the algorithm, ``algo_for_spaces``) and which info key flags success, and checks its reward
contract (``env_contract.py``) on what it declares and on one reset and step;
``make_checked`` is ``gym.make`` with one-line errors that tell an unknown id, a missing
optional dependency (with the command that installs it) and an environment that fails to
build apart; ``make_env_fn`` is the factory of the training environments, each step of
which is checked against the contract.
"""
import numpy as np

from .errors import UsageError

SUCCESS_KEYS = ("landed", "goal")
#: Optional packages of environments, and the command that installs each.
INSTALL_HINTS = {"mo_gymnasium": "pip install -r requirements-mo.txt"}


def make_env_fn(env_id, scalar=None, success_key=None):
    """A picklable factory for one training environment, every step of which is checked
    against the reward contract (``env_contract.ContractWrapper``, with the success flag
    ``success_key``). ``scalar``: None trains on the
    reward vector; ``"original"`` on the environment's original reward
    (``envs.wrappers.OriginalReward``), ``"sum"`` on the sum of its components
    (``envs.wrappers.SummedReward``)."""
    if scalar not in (None, "original", "sum"):
        raise ValueError(f"scalar must be None, 'original' or 'sum', got {scalar!r}")

    def make():
        import gymnasium as gym
        import envs  # noqa: F401  (registers dylam/ environments)
        from envs.wrappers import OriginalReward, SummedReward
        from .env_contract import ContractWrapper, declared_dim
        env = gym.make(env_id)
        env = ContractWrapper(env, declared_dim(env.unwrapped), success_key)
        if scalar == "original":
            return OriginalReward(env)
        return SummedReward(env) if scalar == "sum" else env
    return make


#: pip's name of a module whose name is not its package's.
PIP_NAMES = {"cv2": "opencv-python", "yaml": "pyyaml", "sklearn": "scikit-learn",
             "PIL": "pillow", "Box2D": "box2d-py"}


def _missing_module(error):
    """The name of the module whose absence ``error`` (or what it was raised from) reports,
    or None."""
    while error is not None:
        if isinstance(error, ModuleNotFoundError) and error.name:
            return error.name
        error = error.__cause__ or error.__context__
    return None


def _install_command(module):
    root = module.split(".")[0]
    return INSTALL_HINTS.get(root, f"pip install {PIP_NAMES.get(root, root)}")


def _unknown_message(env_id, error):
    """The one line for an id Gymnasium does not know: the registered namespaces, the
    ``module:`` form, and the id's module where an optional package registers it."""
    import importlib
    from gymnasium.envs.registration import registry
    if ":" not in env_id:
        for package in INSTALL_HINTS:
            try:
                importlib.import_module(package)
            except ImportError:
                continue
            if env_id in registry:
                return (f"unknown environment {env_id!r}: it is registered by {package}, "
                        f"which registers its ids when imported: --env {package}:{env_id}")
    spaces = sorted({s.namespace for s in registry.values() if s.namespace})
    return (f"unknown environment {env_id!r}: {' '.join(str(error).split()).rstrip('.')}; "
            f"registered namespaces: {', '.join(spaces)} (and ids without one, e.g. "
            "CartPole-v1); an environment a package registers when imported takes the "
            "module: form, e.g. --env my_package:MyEnv-v0 or --env "
            "mo_gymnasium:mo-lunar-lander-v3")


class _ModuleRaised(Exception):
    """The user's module of a ``module:Name-v0`` id raised (args: the exception, the module)
    on import, other than for a package it needs that is missing."""


def _import_module_of(env_id):
    """Import the module of a ``module:Name-v0`` id (what ``gym.make`` does first), so that an
    exception raised inside it is told apart from a missing package: ``_ModuleRaised`` for
    the former; a ``ModuleNotFoundError`` of the module itself or of a package it imports
    passes through (``make_checked`` tells those two apart)."""
    import importlib
    if ":" not in env_id:
        return
    module = env_id.split(":")[0]
    try:
        importlib.import_module(module)
    except ModuleNotFoundError:
        raise
    except (Exception, SystemExit) as e:
        import gymnasium as gym
        if isinstance(e, gym.error.DependencyNotInstalled) or _missing_module(e) is not None:
            raise
        raise _ModuleRaised(e, module) from None


def make_checked(env_id):
    """``gym.make(env_id)``, or UsageError telling an unknown id (with the registered
    namespaces and the ``module:`` form), a missing optional dependency (with its install
    command) and an environment that fails to build apart."""
    import gymnasium as gym
    import envs  # noqa: F401  (registers dylam/ environments)
    try:
        _import_module_of(env_id)
        return gym.make(env_id)
    except _ModuleRaised as e:
        cause = e.args[0]
        raise UsageError(f"environment {env_id!r}: importing module {e.args[1]!r} raised "
                         f"{type(cause).__name__}: {' '.join(str(cause).split()) or '(no message)'}"
                         ) from None
    except (gym.error.DependencyNotInstalled, ImportError) as e:
        missing, said = _missing_module(e), " ".join(str(e).split())
        module = env_id.split(":")[0] if ":" in env_id else None
        if (missing is not None and module is not None and missing not in INSTALL_HINTS
                and (module == missing or module.startswith(missing + "."))):
            raise UsageError(f"unknown environment {env_id!r}: there is no module {module!r} "
                             "to import (the module: form imports the module before the id "
                             "is looked up; run from the directory that holds it, or install "
                             "it)") from None
        if missing is None and isinstance(e, gym.error.DependencyNotInstalled):
            raise UsageError(f"environment {env_id!r} needs an optional dependency that is "
                             f"not installed: {said}") from None
        if missing is None:  # the env's own module (its entry point) raised ImportError
            raise UsageError(f"environment {env_id!r} could not be made: importing its entry "
                             f"point raised {type(e).__name__}: {said or '(no message)'}"
                             ) from None
        raise UsageError(f"environment {env_id!r} needs the module {missing!r}, which is not "
                         f"installed ({said}); install it with: "
                         f"{_install_command(missing)}") from None
    except gym.error.Error as e:
        if isinstance(e, gym.error.UnregisteredEnv):
            raise UsageError(_unknown_message(env_id, e)) from None
        raise UsageError(f"environment {env_id!r} could not be made: {type(e).__name__}: "
                         f"{' '.join(str(e).split())}") from None
    except (Exception, SystemExit) as e:  # a registered env that fails to build
        raise UsageError(f"environment {env_id!r} could not be made: {type(e).__name__}: "
                         f"{' '.join(str(e).split())}") from None


def probe_env(env_id):
    """Make one env to learn its reward layout, its spaces and so the algorithm
    (``algo_for_spaces``), and check its reward contract (``env_contract``: what it
    declares, then one reset and one step); UsageError naming the field if it can't."""
    from .env_contract import (ENV_FAILURES, ContractError, check_declared, check_finite,
                                check_reset, check_step, one_line, quiet_reward_warning)
    env = make_checked(env_id)
    broken = f"environment {env_id!r} breaks the reward contract"
    try:
        try:
            declared = check_declared(env.unwrapped)
        except ContractError as e:
            raise UsageError(f"{broken}: {one_line(e)}") from None
        try:
            spaces = algo_for_spaces(env.observation_space, env.action_space)
        except ValueError as e:
            raise UsageError(f"environment {env_id!r} has {one_line(e)}") from None
        # one step tells which info key flags success: "landed" (Lunar Lander), "goal" (soccer)
        names = declared["reward_names"]
        try:
            with quiet_reward_warning():
                reset = env.reset(seed=0)
                step = env.step(env.action_space.sample())
        except ENV_FAILURES as e:  # an env's sys.exit() is its failure too
            raise UsageError(f"environment {env_id!r} failed its first reset and step: "
                             f"{type(e).__name__}: {' '.join(str(e).split()) or '(no message)'}"
                             ) from None
        try:
            check_reset(reset, env.observation_space)
        except ContractError as e:
            raise UsageError(f"{broken} at its first reset: {e}") from None
        info = step[4] if isinstance(step, tuple) and len(step) == 5 else {}
        key = next((k for k in SUCCESS_KEYS if isinstance(info, dict) and k in info), None)
        try:
            check_step(env.observation_space, declared["reward_dim"], step, key)
            check_finite(step[1], names, "its first step")
        except ContractError as e:
            raise UsageError(f"{broken} at its first step: {one_line(e)}") from None
    finally:
        env.close()
    return {**declared, **spaces, "success_key": key}  # spaces: algo, obs_dim, n_out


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
