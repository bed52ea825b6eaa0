"""The reward contract a vector-reward environment keeps with this project, and its checks.

An environment's unwrapped object declares (all optional but the reward's length):

``reward_space``   a 1-D Box of shape (N,) (or ``reward_dim``, N, with it or instead)
``reward_names``   N unique names of letters, digits, ``_ . -`` (``--names``' rule)
``reward_ranges``  shape (N, 2), finite, ``R_min < R_max`` per row (DyLam's per-episode
                   return ranges, not the per-step ``reward_space`` bounds)

each ``reset`` returns ``(obs, info)`` (``check_reset``), and each ``step`` returns a 1-D
reward vector of N numbers (integer or float dtype; a scalar where (N,) is declared is
refused, not broadcast), an observation of the observation space's shape, ``terminated``
and ``truncated`` each a bool or 0/1, and, where ``info`` has the success key (``landed``,
``goal``), a bool, 0 or 1 there (soccer's ``goal`` -1 too: ``FLAG_VALUES``). ``check_declared`` checks what is declared, ``check_step``
one step's values, ``check_finite`` that a probed step's reward is finite (each raises
``ContractError`` naming the field, in one line); ``ContractWrapper`` checks
every step of a run and turns a broken contract into ``EnvContractError`` and an exception
raised by the environment into ``EnvStepError``, both naming the environment's own step.
"""
import contextlib
import re
import warnings

import gymnasium as gym
import numpy as np

#: The start of Gymnasium's passive checker's warning about a reward that is not a number.
REWARD_WARNING = r".*The reward returned by `step\(\)` must be a float"
NUMERIC = "iuf"  # the dtype kinds a reward may have: integers and floats (not bool, complex, str)
PLAIN_FLAGS = (bool, int, float, np.bool_, np.float64, np.float32, np.int64)
#: The values a success flag may take: a landing happened or not; soccer's ``goal`` is +1 for
#: a goal scored and -1 for one conceded (``envs/vss_strat.py``). Any other key: 0 or 1.
FLAG_VALUES = {"goal": (-1, 0, 1)}
#: The types of a plain ``terminated``/``truncated`` (the fast path's; ``check_done`` takes more).
PLAIN_DONE = (bool, np.bool_)
#: What a reward component's name may hold: it becomes a CSV column (``--names``' rule).
NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
#: The exceptions of an environment's own ``step``/``reset`` that are reported as its failure
#: (a ``SystemExit`` too: an env that calls ``sys.exit`` fails its step, it does not end the
#: command); a ``KeyboardInterrupt`` is Ctrl-C and passes through.
ENV_FAILURES = (Exception, SystemExit, GeneratorExit)  # every BaseException but Ctrl-C's


def one_line(text):
    """``text`` with each run of white space that holds a line break made one space (a
    NumPy repr spans lines)."""
    return re.sub(r"\s*\n\s*", " ", str(text))


class ContractError(ValueError):
    """A value the environment declares or returns breaks the contract; ``field`` names it."""

    def __init__(self, field, message):
        super().__init__(one_line(f"{field}: {message}"))
        self.field = field


class EnvContractError(Exception):
    """A step of a running environment broke the contract: ``field``, ``env_step`` (the
    environment's own count of steps since it was made) and the message."""

    def __init__(self, field, message, env_step):
        super().__init__(one_line(f"{field}: {message}"))
        self.field, self.env_step = field, int(env_step)


class EnvStepError(Exception):
    """The environment's own ``step`` or ``reset`` raised; ``cause`` is what it raised."""

    def __init__(self, call, cause, env_step):
        super().__init__(f"its {call} raised {type(cause).__name__}: "
                         f"{' '.join(str(cause).split()) or '(no message)'}")
        self.call, self.cause, self.env_step = call, cause, int(env_step)


def declared_dim(u):
    """The reward length N the unwrapped env ``u`` declares, or None for a scalar reward;
    ``ContractError`` for a ``reward_space`` that is not 1-D or a ``reward_dim`` that is not
    a positive integer or disagrees with it."""
    space, dim = getattr(u, "reward_space", None), getattr(u, "reward_dim", None)
    n = None
    if space is not None:
        shape = getattr(space, "shape", None)
        if not isinstance(shape, tuple) or len(shape) != 1 or shape[0] < 1:
            raise ContractError("reward_space", f"must be 1-D of shape (N,), got {space}")
        n = int(shape[0])
    if dim is not None:
        if isinstance(dim, (bool, np.bool_)) or not isinstance(dim, (int, np.integer)) or dim < 1:
            raise ContractError("reward_dim", f"must be a positive integer, got {dim!r}")
        if n is not None and int(dim) != n:
            raise ContractError("reward_dim", f"is {dim} but reward_space {space} has {n} "
                                "entries")
        n = int(dim)
    return n


def check_names(names, n):
    """The declared ``reward_names`` as a list of str; ``ContractError`` unless they are N
    unique non-empty strings."""
    if isinstance(names, str) or not hasattr(names, "__len__"):
        raise ContractError("reward_names", f"must be a list of {n} strings, got {names!r}")
    names = list(names)
    if len(names) != n:
        raise ContractError("reward_names", f"has {len(names)} names but the reward has {n} "
                            f"components: {names!r}")
    for name in names:
        if not isinstance(name, str) or not name.strip():
            raise ContractError("reward_names", f"{name!r} is not a non-empty string "
                                f"(in {names!r})")
        if not NAME.match(name):
            raise ContractError("reward_names", f"{name!r} is not a name of letters, digits, "
                                f"'_', '.' and '-' (each becomes a CSV column; in {names!r})")
    twice = sorted({x for x in names if names.count(x) > 1})
    if twice:
        raise ContractError("reward_names", f"{', '.join(map(repr, twice))} given twice; "
                            f"each component needs its own name (in {names!r})")
    return names


def check_ranges(ranges, n):
    """The declared ``reward_ranges`` as an (N, 2) float array; ``ContractError`` unless
    finite numbers of that shape with ``R_min < R_max`` in each row."""
    try:
        rr = np.asarray(ranges, dtype=np.float64)
    except (TypeError, ValueError):
        raise ContractError("reward_ranges", f"must be numbers of shape ({n}, 2), got "
                            f"{_show(ranges)}") from None
    if rr.shape != (n, 2):
        raise ContractError("reward_ranges", f"has shape {rr.shape}, expected ({n}, 2): one "
                            "[R_min, R_max] row per component")
    if not np.isfinite(rr).all():
        raise ContractError("reward_ranges", f"must be finite, got {rr.tolist()}")
    bad = np.flatnonzero(rr[:, 0] >= rr[:, 1])
    if len(bad):
        raise ContractError("reward_ranges", f"row {int(bad[0])} is {rr[bad[0]].tolist()}; "
                            "R_min must be below R_max")
    return rr


def check_declared(u):
    """``{"reward_dim", "reward_names", "reward_ranges"}`` of the unwrapped env ``u``, each
    checked (names default to r0, r1, ...; ranges to None); ``ContractError`` otherwise."""
    n = declared_dim(u)
    names = getattr(u, "reward_names", None)
    ranges = getattr(u, "reward_ranges", None)
    if n is None:
        if ranges is not None:
            raise ContractError("reward_ranges", "declared, but the env declares no "
                                "reward_space: a scalar reward has no components to range")
        return {"reward_dim": None, "reward_names": [], "reward_ranges": None}
    names = check_names(names, n) if names is not None else [f"r{i}" for i in range(n)]
    rr = None if ranges is None else check_ranges(ranges, n).tolist()
    return {"reward_dim": n, "reward_names": names, "reward_ranges": rr}


def check_reward(reward, n):
    """``ContractError`` unless ``reward`` is a 1-D vector of ``n`` numbers (a real number
    where ``n`` is None: a scalar reward)."""
    r = reward if type(reward) is np.ndarray else np.asarray(reward)
    if n is None:
        if r.shape != () or r.dtype.kind not in NUMERIC:
            raise ContractError("reward", f"must be a number (the env declares no "
                                f"reward_space), got {_show(reward)}")
    elif r.shape != (n,) or r.dtype.kind not in NUMERIC:
        raise ContractError("reward", f"must be a 1-D vector of {n} numbers (its "
                            f"reward_space), got {_show(reward)}")


def check_obs(obs, space):
    """``ContractError`` unless ``obs`` has the observation space's shape and numbers, finite
    ones (a NaN would only show later, as the policy's output gone NaN)."""
    shape = np.shape(obs)
    o = np.asarray(obs)
    if shape != space.shape or o.dtype.kind not in "biuf":
        raise ContractError("observation", f"must have the observation space's shape "
                            f"{space.shape}, got {_show(obs)}")
    if o.dtype.kind == "f" and not np.isfinite(o).all():
        i = int(np.flatnonzero(~np.isfinite(o.reshape(-1)))[0])
        raise ContractError("observation", f"entry {i} (flat index) is {o.reshape(-1)[i]}; "
                            "an observation must be finite numbers")


def check_flag(info, key):
    """``ContractError`` unless ``info[key]`` (where it is there) is a number or a bool."""
    if key is None or key not in info:
        return
    value = info[key]
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if not isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating)):
        raise ContractError(f'info["{key}"]', f"the success flag must be a number or a bool, "
                            f"got {_show(value)}")
    allowed = FLAG_VALUES.get(key, (0, 1))
    if not any(value == v for v in allowed):
        said = ", ".join(map(str, allowed[:-1])) + f" or {allowed[-1]}"
        raise ContractError(f'info["{key}"]', f"the success flag must be a bool, {said}, "
                            f"got {_show(value)}")


def check_done(value, field):
    """``ContractError`` unless ``terminated``/``truncated`` (``field``) is a bool (Python's
    or NumPy's) or the integer 0 or 1: a string or None would be read as true or false."""
    v = value[()] if isinstance(value, np.ndarray) and value.shape == () else value
    if isinstance(v, (bool, np.bool_)):
        return
    if isinstance(v, (int, np.integer)) and v in (0, 1):
        return
    raise ContractError(field, f"must be a bool (or the integer 0 or 1), got {_show(value)}")


def check_reset(result, space):
    """``(obs, info)`` of one ``reset``; ``ContractError`` unless it is such a pair with an
    observation of the space's shape and a dict."""
    if not isinstance(result, tuple) or len(result) != 2:
        raise ContractError("reset", f"must return (obs, info), got {_show(result)}")
    obs, info = result
    check_obs(obs, space)
    if not isinstance(info, dict):
        raise ContractError("reset", f"its info must be a dict, got {_show(info)}")
    return obs, info


def check_finite(reward, names, where):
    """``ContractError`` naming the first reward component (by ``names``) of ``where`` (e.g.
    "its first step") that is NaN or infinite. (Mid-run, ``NonFiniteError`` of the agent
    names it, as the observation's finiteness is ``check_obs``'.)"""
    r = np.asarray(reward, dtype=np.float64).reshape(-1)
    bad = np.flatnonzero(~np.isfinite(r))
    if len(bad):
        i = int(bad[0])
        name = names[i] if i < len(names) else f"r{i}"
        raise ContractError("reward", f"component {name!r} is {r[i]} at {where}; each "
                            "component must be a finite number")


def check_step(space, n, step, key=None):
    """Check one ``step``'s ``(obs, reward, terminated, truncated, info)``."""
    if not isinstance(step, tuple) or len(step) != 5:
        raise ContractError("step", "must return (obs, reward, terminated, truncated, info), "
                            f"got {_show(step)}")
    obs, reward, terminated, truncated, info = step
    check_reward(reward, n)
    check_obs(obs, space)
    check_done(terminated, "terminated")
    check_done(truncated, "truncated")
    if not isinstance(info, dict):
        raise ContractError("info", f"must be a dict, got {_show(info)}")
    check_flag(info, key)


def _show(value):
    """A short description of a returned value: its type, shape and dtype, or its repr."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    text = " ".join(text.split()) if "\n" in text else text  # a NumPy repr spans lines
    return f"{type(value).__name__} {text[:60] + '...' if len(text) > 60 else text}"


@contextlib.contextmanager
def quiet_reward_warning():
    """Silences Gymnasium's warning that a reward is not a float, and nothing else: a vector
    reward is this project's contract."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=REWARD_WARNING)
        yield


class ContractWrapper(gym.Wrapper):
    """Checks every step and reset of a run's environment against the contract (the reward
    length ``n``, or None for a scalar reward, and the success ``key``) and counts its steps;
    a broken contract raises ``EnvContractError``, an exception of the environment itself
    ``EnvStepError``. The values pass through unchanged."""

    def __init__(self, env, n, key=None):
        super().__init__(env)
        self.n, self.key, self.steps = n, key, 0
        self._flags = FLAG_VALUES.get(key, (0, 1))
        self._reward_shape = () if n is None else (n,)
        self._obs_shape = self.observation_space.shape

    def _sound(self, result):
        """The common case, checked in a fraction of ``check_step``'s time: a 5-tuple of
        arrays of the right shapes and kinds and a flag of a plain type."""
        if type(result) is not tuple or len(result) != 5:
            return False
        obs, reward, terminated, truncated, info = result
        key = self.key
        return (type(reward) is np.ndarray and reward.shape == self._reward_shape
                and reward.dtype.kind in NUMERIC and type(obs) is np.ndarray
                and obs.shape == self._obs_shape and obs.dtype.kind in "biuf"
                and (obs.dtype.kind != "f" or np.isfinite(obs).all())
                and type(terminated) in PLAIN_DONE and type(truncated) in PLAIN_DONE
                and type(info) is dict
                and (key is None or key not in info
                     or (type(info[key]) in PLAIN_FLAGS and info[key] in self._flags)))

    def reset(self, **kwargs):
        try:
            result = self.env.reset(**kwargs)
        except ENV_FAILURES as e:
            raise EnvStepError("reset", e, self.steps) from e
        try:
            obs, info = check_reset(result, self.observation_space)
        except ContractError as e:
            raise EnvContractError(e.field, str(e).partition(": ")[2], self.steps) from None
        return obs, info

    def step(self, action):
        self.steps += 1
        try:
            if self.steps == 1:  # Gymnasium's passive checker looks at the first step only
                with quiet_reward_warning():
                    result = self.env.step(action)
            else:
                result = self.env.step(action)
        except ENV_FAILURES as e:
            raise EnvStepError("step", e, self.steps) from e
        if self._sound(result):
            return result
        try:
            check_step(self.observation_space, self.n, result, self.key)
        except ContractError as e:
            raise EnvContractError(e.field, str(e).partition(": ")[2], self.steps) from None
        return result


def broken_env_message(env_id, error):
    """The line for ``EnvContractError`` or ``EnvStepError``: the environment, the run's
    step (``error.run_step``, where the caller set it) and the environment's own, and what
    broke."""
    run_step = getattr(error, "run_step", None)
    at = (f"at step {run_step:,} of the run (the environment's step {error.env_step:,})"
          if run_step is not None else f"at the environment's step {error.env_step:,}")
    if isinstance(error, EnvStepError):
        return f"environment {env_id!r} failed {at}: {error}"
    return f"environment {env_id!r} broke the reward contract {at}: {error}"
