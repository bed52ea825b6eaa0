"""Environments that break the reward contract (``dylam_np/runs/env_contract.py``), one way
each, for the command-line tests and ``tools/fuzz_cli.py``.

Importing this module registers them, so ``--env tests.broken_envs:NAME-v0`` (the
``module:Name-v0`` form) works from the repository root. Each is ``toy_envs.ToyWalk`` (two
components, ``progress`` and ``cost``, Discrete(2) actions; ``continuous=True`` gives a
Box(1) action and DDPG) with one thing wrong:

* what it declares (``BROKEN_DECLARED``): refused before anything is written;
* what its ``step`` returns or does from its ``after``-th step on (counted over the
  instance's life, so the probe's one step is fine): the run stops with a checkpoint
  (``BROKEN_STEPS``; ``after=1`` breaks at the probe's first step already).
"""
import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import register, registry

from tests.toy_envs import ToyWalk

#: id -> (attribute, value) set on the env: each a declaration that breaks the contract.
BROKEN_DECLARED = {
    "RangesRows-v0": ("reward_ranges", np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, 1.0]])),
    "Ranges1D-v0": ("reward_ranges", np.array([0.0, 1.0])),
    "RangesInverted-v0": ("reward_ranges", np.array([[0.0, 1.0], [0.0, -1.0]])),
    "RangesNaN-v0": ("reward_ranges", np.array([[0.0, np.nan], [-1.0, 0.0]])),
    "NamesFew-v0": ("reward_names", ("progress",)),
    "NamesRepeated-v0": ("reward_names", ("progress", "progress")),
    "NamesEmpty-v0": ("reward_names", ("progress", "")),
    "RewardSpace2D-v0": ("reward_space", gym.spaces.Box(-1.0, 1.0, (2, 1), np.float64)),
    "NamesNotColumns-v0": ("reward_names", ("prog ress", "cost,x")),  # --names refuses them
    "RangesStrings-v0": ("reward_ranges", np.array([["a", "b"], ["c", "d"]])),  # 2-line repr
}
#: id -> what goes wrong in ``step`` (kwargs of ``BrokenStep``).
BROKEN_STEPS = {
    "FloatReward-v0": dict(what="float", after=1),  # a float where (2,) is declared
    "StrFlag-v0": dict(what="flag", after=1),  # info["landed"] = "yes"
    "RaisesFirst-v0": dict(what="raise", after=1),
    "LongerReward-v0": dict(what="longer", after=700),  # the vector grows mid-episode
    "ObsShape-v0": dict(what="obs", after=700),
    "FlagLater-v0": dict(what="flag", after=700),
    "Raises-v0": dict(what="raise", after=700),
    "FloatLater-v0": dict(what="float", after=700),
    "LongerRewardCont-v0": dict(what="longer", after=700, continuous=True),
    "RaisesCont-v0": dict(what="raise", after=700, continuous=True),
    "NaNReward-v0": dict(what="nan", after=1),
    "NaNLater-v0": dict(what="nan", after=700),
    "NaNObs-v0": dict(what="obs_nan", after=1),
    "NaNObsLater-v0": dict(what="obs_nan", after=700),
    "FlagSeven-v0": dict(what="flag7", after=1),  # info["landed"] = 7
    "FlagSevenLater-v0": dict(what="flag7", after=700),
    "TermString-v0": dict(what="term_str", after=1),  # terminated = "no"
    "TermNoneLater-v0": dict(what="term_none", after=700),
    "SysExitFirst-v0": dict(what="sysexit", after=1),
    "SysExit-v0": dict(what="sysexit", after=700),
    "GenExitFirst-v0": dict(what="genexit", after=1),  # a BaseException, not an Exception
    "GenExit-v0": dict(what="genexit", after=700),
    "HugeRewards-v0": dict(what="huge", after=2),  # each step finite, the return not
    "ResetNoInfo-v0": dict(what="reset_info", after=1),  # reset returns (obs, None)
    "ResetNoInfoLater-v0": dict(what="reset_info", after=700),
    "ResetObsOnly-v0": dict(what="reset_obs", after=1),  # reset returns obs alone
    "ResetObsOnlyLater-v0": dict(what="reset_obs", after=700),
}


class BrokenDeclared(ToyWalk):
    """``ToyWalk`` with one declared attribute replaced."""

    def __init__(self, attribute, value, **kwargs):
        super().__init__(**kwargs)
        setattr(self, attribute, value)


class BrokenStep(ToyWalk):
    """``ToyWalk`` whose ``step`` breaks the contract one way (``what``) from its
    ``after``-th step on: ``float`` returns the reward's sum as a float, ``longer`` a
    vector of 3, ``nan`` a NaN cost, ``obs`` an observation of 4 entries, ``obs_nan`` one
    whose first entry is NaN, ``flag`` a string in ``info["landed"]``, ``flag7`` the number 7
    there, ``term_str`` and ``term_none`` a string and None for ``terminated``, ``raise``
    raises RuntimeError, ``sysexit`` calls ``sys.exit(3)``; ``reset_info`` and ``reset_obs``
    break each ``reset`` from then on (an info of None, the observation alone)."""

    def __init__(self, what, after, **kwargs):
        super().__init__(**kwargs)
        self.what, self.after, self.steps = what, int(after), 0

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        if self.steps >= self.after - 1 and self.what == "reset_info":
            return obs, None
        if self.steps >= self.after - 1 and self.what == "reset_obs":
            return obs
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        self.steps += 1
        info = dict(info, landed=bool(terminated))
        if self.steps < self.after or self.what.startswith("reset_"):
            return obs, reward, terminated, truncated, info
        if self.what == "raise":
            raise RuntimeError("the simulator lost its state (a bug of the user's env)")
        if self.what == "sysexit":
            raise SystemExit(3)
        if self.what == "genexit":
            raise GeneratorExit("gen")
        if self.what == "huge":
            return obs, np.array([1e308, reward[1]]), terminated, truncated, info
        if self.what == "nan":
            reward = np.array([reward[0], np.nan])
        elif self.what == "obs_nan":
            obs = obs.copy()
            obs[0] = np.nan
        elif self.what == "flag7":
            info["landed"] = 7
        elif self.what == "term_str":
            terminated = "no"
        elif self.what == "term_none":
            terminated = None
        if self.what == "float":
            reward = float(reward.sum())
        elif self.what == "longer":
            reward = np.append(reward, 0.0)
        elif self.what == "obs":
            obs = np.append(obs, np.float32(0.0))
        elif self.what == "flag":
            info["landed"] = "yes" if terminated else "no"
        return obs, reward, terminated, truncated, info


for _name, (_attribute, _value) in BROKEN_DECLARED.items():
    if _name not in registry:
        register(id=_name, entry_point=BrokenDeclared, disable_env_checker=True,
                 kwargs={"attribute": _attribute, "value": _value})
for _name, _kwargs in BROKEN_STEPS.items():
    if _name not in registry:
        register(id=_name, entry_point=BrokenStep, kwargs=_kwargs, disable_env_checker=True)


class Unseeded(ToyWalk):
    """``ToyWalk`` whose reset ignores its seed (one observation entry drawn from an unseeded
    generator): it keeps the reward contract but fails Gymnasium's ``check_env``."""

    def reset(self, *, seed=None, options=None):
        obs, info = super().reset(seed=seed, options=options)
        obs[2] = np.float32(np.random.default_rng().uniform(-1, 1))
        return obs, info


if "Unseeded-v0" not in registry:
    register(id="Unseeded-v0", entry_point=Unseeded, disable_env_checker=True)


class NeedsBox2D(ToyWalk):
    """Raises Gymnasium's DependencyNotInstalled when made, as Gymnasium's Box2D envs do
    without box2d."""

    def __init__(self, **kwargs):
        raise gym.error.DependencyNotInstalled(
            'Box2D is not installed, you can install it by run `pip install swig` followed by '
            '`pip install "gymnasium[box2d]"`')


class RenderRaises(ToyWalk):
    """Declares ``rgb_array`` rendering, but its ``render`` raises."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, render_mode=None, **kwargs):
        super().__init__(**kwargs)
        self.render_mode = render_mode

    def render(self):
        raise RuntimeError("the renderer lost its window")


for _name, _entry in (("NeedsPackage-v0", "tests.missing_dependency:Env"),
                      ("NeedsBox2D-v0", NeedsBox2D), ("RenderRaises-v0", RenderRaises),
                      ("EntryRaisesImportError-v0", "tests.raises_on_import:Env")):
    if _name not in registry:
        register(id=_name, entry_point=_entry, disable_env_checker=True)
