"""Reward weights: which lambda the actor's objective ``sum_i lambda_i Q_i`` (DDPG) or
``sum_i lambda_i A_i`` (PPO) uses, and how it moves. One file per method, found by the package
itself: a module dropped here whose class is decorated with ``@register`` is a ``--weighting``
choice, with nothing else to edit (``registry.py`` says what the class declares).

* ``static.py``: fixed weights (Section 4.1, Theorem 4.1.1): ``StaticWeights``,
  ``UniformWeights``, and plain PPO/DDPG on one scalar reward (``ScalarReward``,
  ``SummedReward``);
* ``dylam.py``: DyLam, Eqs. 4.5-4.7 (Theorem 4.2.1), with ``AutoRangeDyLam`` (``--ranges auto``,
  beyond the thesis) and the hook a variant overrides, ``weights_from_scores``;
* ``dwa.py``, ``lagrangian.py``: the rivals DyLam is compared with, Dynamic Weight Average
  (Liu et al., 2019) and Lagrange multipliers (Tessler et al., 2019), adapted to read DyLam's
  inverse scores and ranges (``episode_window.py``: what they share);
* ``inputs.py``: the checks every method applies to what it is given;
* ``registry.py``: the table ``--weighting NAME`` reads (``METHODS``).
"""
import importlib
import pkgutil

from .registry import METHODS, method, param_values, register  # noqa: F401

for _module in pkgutil.iter_modules(__path__):  # every method's module registers its class
    importlib.import_module(f"{__name__}.{_module.name}")

from .dwa import DynamicWeightAverage  # noqa: E402,F401
from .dylam import (AutoRangeDyLam, DyLam, dynamic_weights, inverse_score,  # noqa: E402,F401
                    smooth_returns, with_floor)
from .lagrangian import LagrangianWeights  # noqa: E402,F401
from .static import ScalarReward, StaticWeights, SummedReward, UniformWeights  # noqa: E402,F401
