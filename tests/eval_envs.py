"""Environments that break while a trained run is evaluated (tests/test_evaluate_breaks.py):
the spaces of ``tests.toy_envs:ToyVec-v0``, so a run trained there evaluates here.

``NaNSoon-v0``   its second reward component is NaN from the 5th step on
``RaiseSoon-v0`` its step raises RuntimeError from the 5th step on
``NeverEnd-v0``  no episode ever ends (terminated and truncated always False)
"""
import numpy as np
from gymnasium.envs.registration import register, registry

from tests.toy_envs import ToyWalk


class BreaksSoon(ToyWalk):
    def __init__(self, mode, **kwargs):
        super().__init__(**kwargs)
        self.mode, self.count = mode, 0

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        self.count += 1
        if self.mode == "never_end":
            return obs, reward, False, False, info
        if self.count >= 5:
            if self.mode == "raise":
                raise RuntimeError("the simulator lost its state")
            reward = reward.copy()
            reward[1] = np.nan
        return obs, reward, terminated, truncated, info


for _name, _mode in (("NaNSoon-v0", "nan"), ("RaiseSoon-v0", "raise"),
                     ("NeverEnd-v0", "never_end")):
    if _name not in registry:
        register(id=_name, entry_point=BreaksSoon, kwargs={"mode": _mode},
                 disable_env_checker=True)
