"""Static weights: lambda fixed for the whole run (Section 4.1, Theorem 4.1.1).

* ``StaticWeights(lam)``: the designer's weights, ``--weighting static --weights ...``;
* ``UniformWeights(n)``: 1/N each, the static weights nobody chose (a control for DyLam);
* ``ScalarReward`` and ``SummedReward``: plain PPO or DDPG on one scalar reward, the
  environment's own or the components' sum, with weight 1.
"""
import math

import numpy as np

from ..core.state_dicts import check_parts
from .inputs import as_vector, config_values, finite_vector
from .registry import register


def check_static_weights(weights):
    """``ValueError`` unless a run's static weights are >= 0 with one > 0 at least (their
    finiteness is ``StaticWeights``'s check): the command line's rule, and ``from_config``'s.
    A negative weight would have the actor maximise that component's penalty; all zero train
    on nothing. (``StaticWeights`` itself takes any real weights: Theorem 4.1.1 holds for
    them, and Chapter 4's open exercise 1 shows what a negative one does.)"""
    weights = [float(w) for w in weights]
    if all(math.isfinite(w) for w in weights):
        if min(weights) < 0:
            raise ValueError(f"weights must be >= 0 (a negative weight has the actor maximise "
                             f"that component's penalty), got {weights}")
        if max(weights) == 0:
            raise ValueError(f"one weight at least must be > 0 (all zero train on nothing), "
                             f"got {weights}")


@register
class StaticWeights:
    """Fixed weights lambda (Section 4.1, Theorem 4.1.1)."""

    name = "static"
    about = "fixed weights given with --weights (Section 4.1, Theorem 4.1.1)"
    options = ("weights",)

    @classmethod
    def from_config(cls, config):
        """The weights of a run's configuration, held to the command line's rule
        (``check_static_weights``); the constructor itself takes any real weights."""
        (weights,) = config_values(config, cls.name, "weights")
        check_static_weights(as_vector("weights", weights))
        return cls(weights, **config.get("params", {}))

    def __init__(self, lam):
        self.weights = as_vector("weights", lam)
        self.n = self.weights.size

    def add_episode(self, returns):
        as_vector("episode returns", returns, self.n)

    def update(self):
        return self.weights.copy()

    def pop_range_updates(self):
        return []

    def state_dict(self):
        return {"weights": self.weights.copy()}

    def check_state_dict(self, state, where=""):
        """``ValueError`` (one line) unless ``state`` holds ``n`` finite weights."""
        check_parts(state, {"weights": finite_vector(self.n)}, where)

    def load_state_dict(self, state):
        self.check_state_dict(state)
        self.weights = as_vector("weights", state["weights"], self.n)


@register
class UniformWeights(StaticWeights):
    """``lambda_i = 1 / N``: static weights nobody chose."""

    name = "uniform"
    about = "static weights 1/N on the decomposed reward (a control for DyLam)"
    options = ()

    def __init__(self, n):
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        super().__init__(np.full(int(n), 1.0 / int(n)))

    @classmethod
    def from_config(cls, config):
        (names,) = config_values(config, cls.name, "reward_names")
        return cls(len(names), **config.get("params", {}))


@register
class ScalarReward(StaticWeights):
    """Plain PPO or DDPG: one component, the environment's own reward, weight 1."""

    name = "scalar"
    about = "plain PPO or DDPG on the environment's original reward (the baseline)"
    options = ()
    scalar_reward = "original"

    def __init__(self):
        super().__init__([1.0])

    @classmethod
    def from_config(cls, config):
        return cls(**config.get("params", {}))


@register
class SummedReward(ScalarReward):
    """Plain PPO or DDPG on the sum of the reward components: one critic head, weight 1.

    The control that keeps the reward and changes only the weighting: it learns the very
    components DyLam weighs, summed with weight 1 each, where ``scalar`` learns the
    environment's own reward (for Lunar Lander, Gymnasium's, which is not their sum)."""

    name = "scalar_sum"
    about = "plain PPO or DDPG on the sum of the reward components (one critic head)"
    scalar_reward = "sum"
