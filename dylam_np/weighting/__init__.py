"""Reward weights: which lambda the actor's objective ``sum_i lambda_i Q_i`` (DDPG) or
``sum_i lambda_i A_i`` (PPO) uses, and how it moves.

* ``dylam.py``: the thesis's methods: ``StaticWeights`` (Section 4.1, Theorem 4.1.1),
  ``DyLam`` (Eqs. 4.5-4.7, Theorem 4.2.1) and ``AutoRangeDyLam`` (``--ranges auto``, beyond
  the thesis), with plain PPO/DDPG on the scalar reward (``ScalarReward``).
* ``rivals.py``: the methods DyLam is compared with: uniform static weights, Dynamic Weight
  Average (Liu et al., 2019) and Lagrangian multipliers (Tessler et al., 2019).
* ``registry.py``: the table ``--weighting NAME`` reads (``METHODS``); a method is one class.
"""
from .registry import METHODS, method, param_values, register  # noqa: F401
from .dylam import (AutoRangeDyLam, DyLam, ScalarReward, StaticWeights,  # noqa: F401
                    SummedReward, dynamic_weights, inverse_score, smooth_returns)
from .rivals import DynamicWeightAverage, LagrangianWeights, UniformWeights  # noqa: F401
